"""Study 'rigid' of the paper: writes reports/report_rigid.html and .pdf (same as `b1ctrl study rigid`).

Usage: python studies/study_rigid.py [--out DIR] [--data DIR] [--quick]
"""
import sys

from b1ctrl.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "rigid", *sys.argv[1:]]))
