"""Study 'flexible' of the paper: writes reports/report_flexible.html and .pdf (same as `b1ctrl study flexible`).

Usage: python studies/study_flexible.py [--out DIR] [--data DIR] [--quick]
"""
import sys

from b1ctrl.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "flexible", *sys.argv[1:]]))
