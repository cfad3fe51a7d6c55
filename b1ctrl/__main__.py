"""``python -m b1ctrl`` entry point."""
import sys

from b1ctrl.cli import main

sys.exit(main())
