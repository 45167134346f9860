"""The command line's contract over many generated inputs: the properties of
tests/test_cli_properties.py (its strategies, imported) with many more examples. Prints
how many scenario documents and flag sets were tried, the time, how many exited 0 and 2,
and each way the contract broke with hypothesis's minimal example of it.

    python benchmarks/cli_properties.py [--examples 300] [--seed 0] [--only run|sweep]

Exits non-zero if any example broke the contract.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402
from test_cli_properties import (  # noqa: E402
    Broken,
    check_contract,
    known_finding,
    run_examples,
    run_in_folder,
    sweep_examples,
)

PROPERTIES = {"run": run_examples, "sweep": sweep_examples}


def explore(strategy, examples: int, rng_seed: int):
    """Run ``examples`` generated examples without stopping at a failure: the exit codes
    counted, every broken contract kept (kind -> its first example)."""
    codes, broken, seconds, documents = collections.Counter(), {}, [], 0

    @seed(rng_seed)
    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy())
    def one(example):
        nonlocal documents
        argv, text = example
        documents += text is not None
        outcome = run_in_folder(argv, text)
        codes[outcome.code if outcome.raised is None else "raised"] += 1
        seconds.append(outcome.seconds)
        try:
            check_contract(argv, outcome)
        except Broken as err:
            known = known_finding(argv, outcome, err)
            broken.setdefault(f"known: {known}" if known else err.kind, (argv, text, str(err)))

    one()
    return codes, broken, seconds, documents


def minimal(strategy, kind: str, rng_seed: int, budget: int = 200):
    """Hypothesis's minimal example of the broken contract ``kind`` (found again, then
    shrunk), or None when ``budget`` examples did not meet it again."""
    found = []

    @seed(rng_seed)
    @settings(max_examples=budget, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(strategy())
    def one(example):
        argv, text = example
        outcome = run_in_folder(argv, text)
        try:
            check_contract(argv, outcome)
        except Broken as err:
            known = known_finding(argv, outcome, err)
            if (f"known: {known}" if known else err.kind) == kind:
                found[:] = [(argv, text, str(err))]
                raise

    try:
        one()
    except Broken:
        return found[-1] if found else None
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=300, help="examples per property (default 300)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=sorted(PROPERTIES))
    parser.add_argument("--no-shrink", action="store_true", help="print each first example, not the minimal one")
    args = parser.parse_args()
    os.environ.setdefault("PILE_DRAKE_CACHE", tempfile.mkdtemp(prefix="pile_drake_cache_"))
    failed = False
    for name, strategy in PROPERTIES.items():
        if args.only and name != args.only:
            continue
        start = time.perf_counter()
        codes, broken, seconds, documents = explore(strategy, args.examples, args.seed)
        took = time.perf_counter() - start
        tried = sum(codes.values())
        print(
            f"pile-drake {name}: {tried} flag sets ({documents} with a generated scenario document) in {took:.0f} s "
            f"(slowest example {max(seconds, default=0):.1f} s); exit codes "
            + ", ".join(f"{code}: {n}" for code, n in sorted(codes.items(), key=str))
        )
        for kind, first in broken.items():
            failed = failed or not kind.startswith("known: ")
            example = first if args.no_shrink else (minimal(strategy, kind, args.seed) or first)
            argv, text, message = example
            print(f"\n  BROKEN ({kind}): pile-drake {' '.join(argv)}")
            if text is not None:
                print("  scenario.yaml:\n" + "".join(f"    | {line}\n" for line in text.splitlines()), end="")
            print("  " + "\n  ".join(message.splitlines()[1:6]))
        if not broken:
            print("  the contract held for every example")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
