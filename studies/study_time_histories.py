"""Study 'time-histories' of the paper: writes reports/report_time_histories.html and .pdf (same as `b1ctrl study time-histories`).

Usage: python studies/study_time_histories.py [--out DIR] [--data DIR] [--quick]
"""
import sys

from b1ctrl.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "time-histories", *sys.argv[1:]]))
