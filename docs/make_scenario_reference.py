"""Write docs/scenario.md, the scenario format reference, from the model.

    python docs/make_scenario_reference.py [--check]

The page is rendered by manet_sim.scenario.reference.markdown() from the
keys, defaults and checks of manet_sim/scenario/model.py; rerun this after
changing them. With --check, write nothing and exit 1 if the page is stale.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from manet_sim.scenario.reference import markdown

PAGE = Path(__file__).resolve().parent / "scenario.md"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if docs/scenario.md is stale, write nothing")
    args = parser.parse_args()
    text = markdown()
    if args.check:
        stale = not PAGE.is_file() or PAGE.read_text(encoding="utf-8") != text
        print(f"{PAGE}: {'stale' if stale else 'up to date'}")
        return 1 if stale else 0
    PAGE.write_text(text, encoding="utf-8")
    print(f"written {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
