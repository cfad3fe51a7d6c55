"""Study 'scas-c1' of the paper: writes reports/report_scas_c1.html and .pdf (same as `b1ctrl study scas-c1`).

Usage: python studies/study_scas_c1.py [--out DIR] [--data DIR] [--quick]
"""
import sys

from b1ctrl.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "scas-c1", *sys.argv[1:]]))
