import sys

from fxcb.cli import main

sys.exit(main())
