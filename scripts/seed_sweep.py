#!/usr/bin/env python3
"""Re-run statistical verdicts over many seeds and count their failures (issue 37 item 7).

Not part of CI. Every statistical test of the suite passes for one fixed seed; this
script measures how often the verdicts those tests rely on fail when only the seed
changes. For each campaign given (default: the cheap shipped campaigns whose cells are
all judged against an exact theory), each of SEEDS seeds replaces the campaign's
`seed = …` line, the campaign is run (one thread) and analysed (`analyze --json`), and
each (cell, channel, check) failure is counted. A verdict that fails by design (a wrong
generator) fails at every seed; a correct one should fail at about its false-fail rate
(the acceptance rule's family-wise 1 % per verdict, docs/design/test-statistics.md).

    cargo build --release
    nice -n 19 python3 scripts/seed_sweep.py --seeds 20 [--campaign campaigns/X.toml ...]

Prints one line per verdict that failed at least once, then per campaign the number of
gust verdicts, verdict failures and check failures, and the JSON summary with --json.
"""

import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT = ["campaigns/quick.toml", "campaigns/generators.toml", "campaigns/integrators.toml"]


def run(binary, spec_text, name, seed, tmp):
    spec = os.path.join(tmp, f"{name}-{seed}.toml")
    with open(spec, "w") as f:
        f.write(re.sub(r"(?m)^seed\s*=\s*\d+", f"seed = {seed}", spec_text, count=1))
    out = os.path.join(tmp, f"{name}-{seed}")
    subprocess.run([binary, "run", spec, "--out", out, "--quiet", "--threads", "1"],
                   check=False, stdout=subprocess.DEVNULL)
    a = subprocess.run([binary, "analyze", out, "--json", "--no-stats"],
                       capture_output=True, text=True)
    shutil.rmtree(out, ignore_errors=True)
    os.remove(spec)
    return json.loads(a.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first", type=int, default=1000, help="first seed")
    ap.add_argument("--campaign", action="append")
    ap.add_argument("--binary", default=os.path.join(ROOT, "target/release/beaver-mc"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    campaigns = args.campaign or DEFAULT
    summary = {}
    with tempfile.TemporaryDirectory(prefix="seed-sweep-") as tmp:
        for c in campaigns:
            path = c if os.path.isabs(c) else os.path.join(ROOT, c)
            text = open(path).read()
            if not re.search(r"(?m)^seed\s*=", text):
                sys.exit(f"{c}: no `seed = …` line")
            name = os.path.splitext(os.path.basename(c))[0]
            verdict_fails = collections.Counter()
            check_fails = collections.Counter()
            n_verdicts = 0
            for k in range(args.seeds):
                seed = args.first + k
                a = run(args.binary, text, name, seed, tmp)
                for r in a["results"]:
                    if r["kind"] != "gust" or not r.get("verdict"):
                        continue
                    n_verdicts += 1
                    key = f"cell {r['cell_index']} {r['channel']}"
                    if not r["verdict"]["pass"]:
                        verdict_fails[key] += 1
                    for ch in r["verdict"]["checks"]:
                        if not ch["pass"]:
                            check_fails[f"{key} {ch['name']}"] += 1
                print(f"{name} seed {seed}: {sum(verdict_fails.values())} verdict failures so far",
                      file=sys.stderr, flush=True)
            per_seed = n_verdicts // args.seeds
            always = {k: v for k, v in verdict_fails.items() if v == args.seeds}
            chance = {k: v for k, v in verdict_fails.items() if v < args.seeds}
            for k, v in sorted(verdict_fails.items()):
                print(f"{name}: {k}: failed {v}/{args.seeds}")
            n_chance = per_seed - len(always)
            print(f"{name}: {per_seed} gust verdicts per seed; {len(always)} fail at every seed "
                  f"(by design); the other {n_chance} × {args.seeds} seeds = "
                  f"{n_chance * args.seeds} verdicts: {sum(chance.values())} failed")
            summary[name] = {
                "seeds": args.seeds,
                "first_seed": args.first,
                "gust_verdicts_per_seed": per_seed,
                "fail_every_seed": sorted(always),
                "chance_failures": chance,
                "chance_verdicts": n_chance * args.seeds,
                "check_failures": dict(check_fails),
            }
    if args.json:
        print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
