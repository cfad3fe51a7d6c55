"""Study 'scas-c0' of the paper: writes reports/report_scas_c0.html and .pdf (same as `b1ctrl study scas-c0`).

Usage: python studies/study_scas_c0.py [--out DIR] [--data DIR] [--quick]
"""
import sys

from b1ctrl.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "scas-c0", *sys.argv[1:]]))
