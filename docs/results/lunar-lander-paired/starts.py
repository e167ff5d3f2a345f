"""The paired experiment's start policies against what re-training made of them.

Reads ``starts.jsonl`` (written by ``starts.sh``: each start policy on the 2500 scenarios of the
final test, and one continued run re-evaluated as a check that they are the same scenarios) and
the run records in ``runs/``; prints, per start, its failure rate and each row's final and
selected failure rate, then each row's paired difference from the start
(`experiments.start_policies`).

    python docs/results/lunar-lander-paired/starts.py
"""

from pathlib import Path

from experiments.start_policies import folder_report

if __name__ == "__main__":
    print(folder_report(Path(__file__).parent), end="")
