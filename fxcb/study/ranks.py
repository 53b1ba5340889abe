"""Independent jobs on groups of MPI ranks: the launcher's ranks split into groups
(sub-communicators), each group running its share of the jobs one after the other.

Used by ``fxcb sweep`` (a point per job) and ``fxcb study`` (a mesh group or a
reference solution per job).  Under ``mpirun -n N`` with R ranks per job there are
G = N / R groups; job j goes to a group by :func:`assign`, and runs on that group's
communicator exactly as a run of that job alone on R ranks would.  Nothing here
schedules across machines: the cluster's own MPI launcher places the ranks.
"""
from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def split(comm: Any, ranks_per_point: int) -> tuple[Any, int, int]:
    """(this rank's group communicator, its group, the number of groups) for groups
    of ``ranks_per_point`` consecutive ranks of ``comm``.

    Raises:
        ValueError: the ranks are not a whole number of groups (names the option).
    """
    groups = group_count(comm.size, ranks_per_point)
    if groups == 1:
        return comm, 0, 1
    color = comm.rank // ranks_per_point
    return comm.Split(color, comm.rank), color, groups


def group_count(size: int, ranks_per_point: int) -> int:
    """The number of groups of ``ranks_per_point`` ranks among ``size``.

    Raises:
        ValueError: the ranks are not a whole number of groups (names the option).
    """
    if ranks_per_point < 1 or size % ranks_per_point:
        raise ValueError(f"--ranks-per-point: {ranks_per_point} does not divide the "
                         f"{size} MPI ranks")
    return size // ranks_per_point


def portable(exc: BaseException) -> BaseException:
    """``exc`` if it pickles (to be raised on every rank), else a RuntimeError with
    its message.
    """
    try:
        pickle.dumps(exc)
    except Exception:  # noqa: BLE001 (any pickling failure)
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


def assign(costs: Sequence[float], groups: int) -> list[int]:
    """The group of each job: longest first to the least loaded group (LPT, within
    4/3 of the best makespan), ties to the lower group; deterministic.

    Args:
        costs: (n_jobs,) an estimate of each job's cost (any unit, ≥ 0).
        groups: G ≥ 1.

    Returns:
        (n_jobs,) group indices in [0, G).
    """
    load = [0.0] * groups
    out = [0] * len(costs)
    for j in sorted(range(len(costs)), key=lambda i: (-costs[i], i)):
        g = min(range(groups), key=lambda k: (load[k], k))
        out[j] = g
        load[g] += max(float(costs[j]), 0.0)
    return out


def run_on_groups(jobs: Sequence[T], run: Callable[[T, Any, int], R], *,
                  comm: Any = None, ranks_per_point: int = 1,
                  costs: Sequence[float] | None = None,
                  order: Sequence[int] | None = None) -> list[R] | None:
    """``run(job, group_comm, index)`` for every job, on groups of ``ranks_per_point``
    ranks of ``comm`` (default MPI.COMM_WORLD).  Collective.

    Each group runs its jobs (:func:`assign` by ``costs``, or round-robin without)
    in the order ``order`` (default: index order).  The results of each group's rank
    0 are gathered on the world's rank 0.

    Returns:
        On the world's rank 0 the results in job order; None on the other ranks.

    Raises:
        ValueError: ``ranks_per_point`` does not divide the ranks.
        Exception: the error of the first failing job (in job order), on every rank;
            a group stops at its first failure.
    """
    from mpi4py import MPI

    world = comm if comm is not None else MPI.COMM_WORLD
    sub, group, groups = split(world, ranks_per_point)
    owner = (assign(costs, groups) if costs is not None
             else [j % groups for j in range(len(jobs))])
    sequence = list(order) if order is not None else list(range(len(jobs)))
    mine: list[tuple[int, R]] = []
    failed: tuple[int, BaseException] | None = None
    for j in sequence:
        if owner[j] != group:
            continue
        try:
            mine.append((j, run(jobs[j], sub, j)))
        except Exception as exc:  # noqa: BLE001 (re-raised on every rank below)
            failed = (j, portable(exc))
            break
    parts = world.gather((mine if sub.rank == 0 else [], failed if sub.rank == 0 else None),
                         root=0) or []
    error: BaseException | None = None
    results: list[R] = []
    if world.rank == 0:
        errors = sorted((f for _, f in parts if f is not None), key=lambda f: f[0])
        error = errors[0][1] if errors else None
        results = [r for _, r in sorted((p for ms, _ in parts for p in ms),
                                        key=lambda p: p[0])]
    error = world.bcast(error, root=0)
    if sub is not world:
        sub.Free()
    if error is not None:
        raise error
    return results if world.rank == 0 else None
