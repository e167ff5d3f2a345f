"""`python docs/results/lunar-lander-paired40/starts.py`: the converged start policies
(starts.jsonl, from starts.sh) beside what base and gc re-training made of them (runs/)."""

from pathlib import Path

from experiments.start_policies import folder_report

if __name__ == "__main__":
    print(folder_report(Path(__file__).parent), end="")
