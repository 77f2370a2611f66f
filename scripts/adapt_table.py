"""The README's table of ``xcsf-arm adapt`` runs: one row per run folder (``adapt.json``), at the
change (step 0), after 2,000 movements and at the end; mean over the seeds and [min, max].

    python scripts/adapt_table.py docs/adapt/*/
"""
from __future__ import annotations

import json
import sys
from pathlib import Path


def _cell(stats: dict, fmt: str) -> str:
    if stats["mean"] is None:
        return "-"
    if stats["min"] == stats["max"]:
        return format(stats["mean"], fmt)
    return f"{format(stats['mean'], fmt)} [{format(stats['min'], fmt)}, {format(stats['max'], fmt)}]"


def rows(folder: Path) -> list[str]:
    result = json.loads((folder / "adapt.json").read_text())
    config = result["config"]
    change = ", ".join(config["changes"]) + (" (practice: random tests)" if config.get("act_on") == "random" else "") \
        + (" (GA on while adapting)" if config.get("ga_while_adapting") else "")
    out = []
    for condition, curve in result["aggregate"].items():
        picks = [0] if condition == "frozen" else sorted({1, len(curve["steps"]) - 1})
        for i in picks:
            reached = [v for v in curve["steps_to_goal"].values()]
            out.append(f"| {change} | {condition} | {curve['steps'][i] if condition != 'frozen' else 'any'} | "
                       f"{_cell(curve['success_rate'][i], '.3f')} | {_cell(curve['path_efficiency'][i], '.4f')} | "
                       f"{_cell(curve['prediction_error'][i], '.2e')} | "
                       f"{' '.join('-' if v is None else str(v) for v in reached)} |")
    return out


def main(folders) -> None:
    print("| change | condition | steps | success | path efficiency | prediction error | steps to >= 95% (per seed) |")
    print("|---|---|---|---|---|---|---|")
    for f in folders:
        for line in rows(Path(f)):
            print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
