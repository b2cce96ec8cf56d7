#!/usr/bin/env python3
"""Capture the CLI's refusal messages: exit status and stderr (and, for `verify`, stdout)
of every case of a corpus of hostile invocations, for one binary, into one file.

    scripts/capture_messages.py BINARY OUT.txt [--work DIR] [--campaigns all|quick]

Run it with two builds and diff the files: the messages must be byte-identical (issue
29, structured errors). The corpus follows tests/it/hostile.rs (every numeric key of the
shipped campaigns set to hostile values, deleted or retyped; an unknown key; a duplicate
key; grids and counts that would wrap; bytes that are not text; deep nesting; hostile
flags) and the refusal cases of tests/it/cli.rs, integrity.rs and campaign.rs (damaged,
staged, uncommitted and swapped parts; another numerics version; a folder holding
another campaign; an incomplete dataset analysed; operating points that cannot be
trimmed; I/O failures; malformed manifests and markers).

Every case runs in the same work folder (removed first), so paths in messages agree
between the two runs. Datasets are made by the binary under test.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAMPAIGNS = os.path.join(ROOT, "campaigns")
QUICK = os.path.join(CAMPAIGNS, "quick.toml")
TIMEOUT = 60


# --- a TOML writer (inline tables: enough for campaign files) -----------------------


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def toml_dump(t):
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in t.items())


def numeric_keys(t, prefix=()):
    """Every (table path, key) with a numeric value, as tests/it/hostile.rs finds them."""
    out = []
    for k, v in t.items():
        path = prefix + (k,)
        if isinstance(v, dict):
            out += numeric_keys(v, path)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append(path)
        elif isinstance(v, list) and v and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v
        ):
            out.append(path)
    return out


def set_key(t, path, v, delete=False):
    t = json.loads(json.dumps(t))  # deep copy (campaign files hold no nan/inf)
    cur = t
    for p in path[:-1]:
        cur = cur[p]
    if delete:
        del cur[path[-1]]
    else:
        cur[path[-1]] = v
    return t


HOSTILE = [
    ("nan", float("nan")),
    ("inf", float("inf")),
    ("-inf", float("-inf")),
    ("0", 0),
    ("-1", -1),
    ("huge", 1e300),
    ("tiny", 1e-300),
    ("i64max", 2**63 - 1),
    ("string", "x"),
    ("table", {}),
]


def spec_cases(name, text):
    base = tomllib.loads(text)
    cases = []
    for k in numeric_keys(base):
        for hname, v in HOSTILE:
            cases.append((f"{name}: {'.'.join(k)} = {hname}", toml_dump(set_key(base, k, v)).encode()))
        cases.append((f"{name}: {'.'.join(k)} deleted", toml_dump(set_key(base, k, None, True)).encode()))
    unknown = dict(base)
    unknown["no_such_section"] = 1
    cases.append((f"{name}: unknown key", toml_dump(unknown).encode()))
    cases.append((f"{name}: duplicate key", (text + '\n[campaign]\nname = "again"\n').encode()))
    return cases


def special_spec_cases():
    quick = open(QUICK).read()
    many = ",".join(f"{40 + i % 10}.0" for i in range(1, 1001))
    big = (
        '[campaign]\nname = "g"\nreplicates = 1\nduration = 1.0\n[operating_point]\n'
        f"speed = [{many}]\naltitude = [{many}]\nrpm = [{many}]\n"
    )
    head = '[campaign]\nname = "ig"\nreplicates = 2\nduration = 20.0\n[campaign.psd]\nnperseg = 256\n'
    cases = [
        ("10^9-cell grid", big.encode()),
        ("replicates wrap", quick.replace("replicates = 8", "replicates = 4611686018427387905").encode()),
        ("block_size max", quick.replace("block_size = 2 ", "block_size = 9223372036854775807 ").encode()),
        ("block_size 1e9", quick.replace("block_size = 2 ", "block_size = 1000000000 ").encode()),
        ("duration 1e7", quick.replace("duration = 20.0", "duration = 1e7").encode()),
        ("replicates 1e12", quick.replace("replicates = 8", "replicates = 1000000000000").encode()),
        ("non-UTF-8", quick.encode() + b"\n# \xff\xfe\n"),
        ("deep nesting", ("x = " + "[" * 100_000 + "1" + "]" * 100_000).encode()),
        ("long name", quick.replace('name = "quick"', 'name = "' + "x" * 10_000 + '"').encode()),
        ("nperseg over record", quick.replace("nperseg = 256 ", "nperseg = 4096 ").encode()),
        ("rotational channel without rotational cells",
         quick.replace('channels = ["V_mps", "alpha_rad"', 'channels = ["pg_radps", "V_mps", "alpha_rad"').encode()),
        ("preset with sigma", (head + '[turbulence]\npreset = "oloop2"\nsigma_u = [1.0, 2.0]\n').encode()),
        ("preset-one", (head + "[turbulence]\nsigma_w = 2.0\n").encode()),
        ("noise-dt per-step", (head + '[turbulence]\nnoise = "per-step"\nnoise_dt = [0.01, 0.02]\n'
                               '[integrator]\nmethod = "rk4"\nstep = 0.005\n').encode()),
        ("channels twice", head.replace("[campaign.psd]", 'timeseries = { channels = ["V_mps", "V_mps"] }\n[campaign.psd]').encode()),
        ("untrimmable altitude", (head + "[operating_point]\naltitude = 20000.0\n").encode()),
        ("untrimmable climb", (head + "[operating_point]\ngamma = 0.3\n").encode()),
        ("untrimmable descent", (head + "[operating_point]\ngamma = -0.4\n").encode()),
        ("unknown method", (head + '[integrator]\nmethod = "rk5"\n').encode()),
        ("unknown preset", (head + '[turbulence]\npreset = "hurricane"\n').encode()),
        ("missing initial file", (head + '[operating_point]\ninitial = "no-such-file.json"\n').encode()),
    ]
    return cases


# --- running -------------------------------------------------------------------------


def run(binary, args, env=None):
    e = dict(os.environ)
    e.pop("SLURM_ARRAY_TASK_ID", None)
    e.pop("SLURM_ARRAY_TASK_COUNT", None)
    e.pop("SLURM_CPUS_PER_TASK", None)
    if env:
        e.update(env)
    try:
        p = subprocess.run([binary] + args, stdin=subprocess.DEVNULL, capture_output=True, env=e, timeout=TIMEOUT)
        return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")
    except subprocess.TimeoutExpired:
        return -9, "", "timed out\n"


class Capture:
    def __init__(self, binary, work):
        self.binary = binary
        self.work = work
        self.records = []

    def case(self, name, args, env=None, stdout=False):
        code, out, err = run(self.binary, args, env)
        rec = f"=== {name}\n$ {' '.join(args)}\nexit {code}\n"
        if stdout:
            rec += "--- stdout\n" + out
        rec += "--- stderr\n" + err
        self.records.append(rec)
        return code

    def w(self, *p):
        return os.path.join(self.work, *p)

    def dataset(self, name, spec=QUICK, env=None):
        d = self.w(name)
        shutil.rmtree(d, ignore_errors=True)
        code, _, err = run(self.binary, ["run", spec, "--out", d, "--quiet", "--threads", "2"], env)
        if env is None and code != 0:
            sys.exit(f"making dataset {name} failed ({code}): {err}")
        return d


def spec_corpus(c, which):
    names = sorted(f for f in os.listdir(CAMPAIGNS) if f.endswith(".toml"))
    if which == "quick":
        names = ["quick.toml"]
    cases = []
    for n in names:
        cases += spec_cases(n, open(os.path.join(CAMPAIGNS, n)).read())
    cases += special_spec_cases()
    os.makedirs(c.w("specs"), exist_ok=True)
    for i, (what, text) in enumerate(cases):
        p = c.w("specs", f"case-{i}.toml")
        with open(p, "wb") as f:
            f.write(text)
        c.case(f"spec {what}", ["run", "--dry-run", p])
    # The refusals that need `run` itself (they are checked before anything is written).
    for what in ["untrimmable altitude", "preset with sigma", "channels twice"]:
        i = [w for w, _ in cases].index(what)
        c.case(f"run spec {what}", ["run", c.w("specs", f"case-{i}.toml"), "--out", c.w("specs", f"out-{i}")])


def flag_corpus(c):
    o = c.w("flags", "run.parquet")
    q = c.w("flags", "q")
    os.makedirs(c.w("flags"), exist_ok=True)
    cases = [
        # tests/it/hostile.rs
        ["simulate", "--step", "1e-308", "--integrator", "rk4", "--out", o],
        ["simulate", "--output-rate", "1e23", "--out", o],
        ["simulate", "--speed", "nan", "--out", o],
        ["simulate", "--input", "elevator:block:amplitude=1,amplitude=2,start=1,duration=1", "--out", o],
        ["simulate", "--input", "elevator:block:amplitude=1,,start=1,duration=1", "--out", o],
        ["simulate", "--gust", "w:1-cos:amplitude=1,start=1,duration=3,", "--out", o],
        ["run", QUICK, "--out", q, "--threads", "10000"],
        ["run", QUICK, "--out", q, "--threads", "0"],
        ["run", QUICK, "--out", q, "--shard", "3/2"],
        ["run", QUICK, "--out", q, "--shard", "x"],
        # tests/it/cli.rs
        ["trim", "--speed", "-1"],
        ["trim", "--pz", "99"],
        ["trim", "--gamma", "0.3"],
        ["trim", "--gamma", "-0.4"],
        ["trim", "--speed", "20"],
        ["trim", "--altitude", "20000"],
        ["linearize", "--altitude", "nan"],
        ["linearize", "--gamma", "0.3"],
        ["trim", "--gamma", "0", "--pz", "20"],
        ["simulate", "--gamma", "0.3", "--duration", "1", "--out", o],
        ["simulate", "--turbulence", "custom", "--sigma-w", "-1"],
        ["simulate", "--turbulence", "custom", "--length-u", "0"],
        ["simulate", "--noise-dt", "0"],
        ["simulate", "--noise-dt", "-0.01"],
        ["simulate", "--integrator", "rk5"],
        ["simulate", "--integrator", "rk4"],
        ["simulate", "--filter", "fancy"],
        ["simulate", "--noise", "pink"],
        ["simulate", "--filter", "discrete", "--noise", "per-step"],
        ["simulate", "--input", "elevator:block:amplitude=1"],
        ["simulate", "--duration", "-5"],
        ["simulate", "--initial", c.w("no-such-initial.json"), "--out", o],
        ["simulate", "--duration", "1", "--out", "/dev/null/run.parquet"],
        ["slurm", QUICK, "--out", c.w("slurm"), "--tasks", "100"],
        ["slurm", QUICK, "--out", c.w("slurm"), "--tasks", "0"],
        ["slurm", QUICK, "--out", c.w("slurm"), "--tasks", "2", "--time", "1h"],
        ["slurm", QUICK, "--out", c.w("slurm"), "--tasks", "2", "--partition", "a;b"],
        ["slurm", QUICK, "--out", c.w("slurm"), "--tasks", "2", "--cpus-per-task", "0"],
        # tests/it/linear.rs
        ["bode", "--input", "nose"],
        ["bode", "--input", "elevator", "--outputs", "beta"],
        ["bode", "--input", "elevator", "--model", "side"],
        ["bode", "--input", "elevator", "--from", "10", "--to", "1"],
        ["bode", "--input", "elevator", "--out", "x.pdf"],
        ["bode", "--input", "elevator", "--gamma", "0.3"],
        # files that are not there
        ["run", c.w("no-such.toml"), "--dry-run"],
        ["run", c.w("flags"), "--dry-run"],
        ["analyze", c.w("no-such-dataset")],
        ["report", c.w("no-such-dataset")],
        ["verify", c.w("no-such-dataset")],
        ["verify", c.w("flags")],
        ["run", QUICK, "--out", "/dev/null/ds"],
    ]
    for a in cases:
        c.case("flags " + " ".join(a).replace(c.work, "WORK"), a, stdout=a[0] == "verify")


def check_series_corpus(c):
    d = c.w("series")
    os.makedirs(d, exist_ok=True)
    notpq = os.path.join(d, "not.parquet")
    with open(notpq, "wb") as f:
        f.write(b"not parquet at all")
    csv = os.path.join(d, "bad.csv")
    with open(csv, "w") as f:
        f.write("run_index,ug\n0,1.0\n0,x\n")
    short = os.path.join(d, "short.csv")
    with open(short, "w") as f:
        f.write("run_index,ug\n" + "".join(f"0,{(i % 7) * 0.1}\n" for i in range(100)))
    two = os.path.join(d, "two-short.csv")
    with open(two, "w") as f:
        f.write("run_index,ug\n" + "".join(f"{r},{((i * 7 + r) % 11) * 0.1}\n" for r in range(2) for i in range(100)))
    long = os.path.join(d, "two-long.csv")
    with open(long, "w") as f:
        f.write("run_index,ug\n" + "".join(f"{r},{((i * 7 + r) % 11) * 0.1}\n" for r in range(2) for i in range(2048)))
    unequal = os.path.join(d, "unequal.csv")
    with open(unequal, "w") as f:
        f.write("run_index,ug\n" + "".join(f"{r},{(i % 5) * 0.1}\n" for r in range(2) for i in range(600 - 10 * r)))
    base = ["--column", "ug", "--component", "u", "--fs", "50", "--speed", "45", "--length", "150", "--sigma", "1"]
    for name, f, extra in [
        ("not parquet", notpq, []),
        ("missing", os.path.join(d, "none.parquet"), []),
        ("bad csv", csv, []),
        ("short records", short, []),
        ("short records nperseg", short, ["--nperseg", "4096"]),
        ("noise-dt without zoh", short, ["--noise-dt", "0.01"]),
        ("zoh without noise-dt", short, ["--sampling", "zoh"]),
        ("bad fs", short, ["--fs", "-1"]),
        ("records shorter than a segment", two, []),
        ("records shorter than --nperseg", two, ["--nperseg", "128"]),
        ("records of unequal length", unequal, []),
        ("too many theory lags", long, ["--sampling", "zoh", "--noise-dt", "1e-7"]),
    ]:
        args = ["check-series", f] + (base if "--fs" not in extra else [x for x in base if x not in ("--fs", "50")])
        c.case(f"check-series {name}", args + extra)


def dataset_corpus(c):
    q = "_campaign.json"
    # Damaged parts: garbage, truncated, swapped; analyze, report, verify; analyze --no-verify.
    damages = {
        "garbage": ("psd/part-000003.parquet", lambda p: open(p, "wb").write(b"not parquet at all")),
        "truncated": ("runs/part-000005.parquet", lambda p: open(p, "r+b").truncate(os.path.getsize(p) // 2)),
        "swapped": ("timeseries/part-000007.parquet",
                    lambda p: shutil.copy(p.replace("part-000007", "part-000006"), p)),
        "missing": ("runs/part-000002.parquet", os.remove),
    }
    for what, (part, damage) in damages.items():
        ds = c.dataset(f"dmg-{what}")
        damage(os.path.join(ds, part))
        for cmd in (["analyze", ds], ["report", ds], ["verify", ds], ["verify", ds, "--json"],
                    ["analyze", ds, "--no-verify"]):
            c.case(f"damaged {what}: {' '.join(cmd[:1] + cmd[2:])}", cmd, stdout=cmd[0] == "verify")
    # Several damaged blocks.
    ds = c.dataset("dmg-several")
    for p in ["psd/part-000003.parquet", "runs/part-000009.parquet"]:
        open(os.path.join(ds, p), "wb").write(b"x")
    for cmd in (["analyze", ds], ["verify", ds]):
        c.case(f"damaged several: {cmd[0]}", cmd, stdout=cmd[0] == "verify")
    # A part moved back to _staging/ (an interrupted commit) and an uncommitted part.
    ds = c.dataset("staged")
    os.makedirs(os.path.join(ds, "_staging", "runs"), exist_ok=True)
    shutil.move(os.path.join(ds, "runs/part-000004.parquet"), os.path.join(ds, "_staging/runs/part-000004.parquet"))
    for cmd in (["analyze", ds], ["report", ds], ["verify", ds], ["verify", ds, "--json"]):
        c.case(f"staged: {' '.join(cmd[:1] + cmd[2:])}", cmd, stdout=cmd[0] == "verify")
    ds = c.dataset("orphan")
    shutil.copy(os.path.join(ds, "runs/part-000003.parquet"), os.path.join(ds, "runs/part-000099.parquet"))
    for cmd in (["analyze", ds], ["report", ds], ["verify", ds], ["verify", ds, "--json"]):
        c.case(f"uncommitted part: {' '.join(cmd[:1] + cmd[2:])}", cmd, stdout=cmd[0] == "verify")
    # Another numerics version: in a block's marker, in the campaign claim.
    ds = c.dataset("numerics-block")
    m = os.path.join(ds, "_blocks/block-000004.json")
    t = json.load(open(m))
    t["numerics"] = 1
    json.dump(t, open(m, "w"), indent=2)
    for cmd in (["analyze", ds], ["verify", ds], ["run", QUICK, "--out", ds, "--resume", "--quiet"]):
        c.case(f"numerics block: {cmd[0]}", cmd, stdout=cmd[0] == "verify")
    ds = c.dataset("numerics-claim")
    m = os.path.join(ds, q)
    t = json.load(open(m))
    t["numerics"] = 1
    json.dump(t, open(m, "w"), indent=2)
    c.case("numerics claim: run --resume", ["run", QUICK, "--out", ds, "--resume", "--quiet"])
    # A folder holding another campaign: with its manifest, with blocks only, with the claim only.
    other = c.w("other.toml")
    open(other, "w").write(open(QUICK).read().replace('name = "quick"', 'name = "other"'))
    ds = c.dataset("held")
    c.case("held: run other", ["run", other, "--out", ds, "--quiet"])
    c.case("held: run other --resume", ["run", other, "--out", ds, "--quiet", "--resume"])
    c.case("held: run same (no --resume)", ["run", QUICK, "--out", ds, "--quiet"])
    c.case("held: run other shard", ["run", other, "--out", ds, "--quiet", "--shard", "0/2"])
    ds = c.dataset("held-blocks")
    os.remove(os.path.join(ds, "manifest.json"))
    c.case("held blocks: run other", ["run", other, "--out", ds, "--quiet"])
    ds = c.dataset("held-claim")
    for sub in ["_blocks", "runs", "psd", "timeseries", "_claims"]:
        shutil.rmtree(os.path.join(ds, sub), ignore_errors=True)
    os.remove(os.path.join(ds, "manifest.json"))
    c.case("held claim: run other", ["run", other, "--out", ds, "--quiet"])
    # Incomplete: a run stopped after 3 blocks.
    ds = c.w("incomplete")
    shutil.rmtree(ds, ignore_errors=True)
    c.case("incomplete: the aborted run",
           ["run", QUICK, "--out", ds, "--quiet", "--threads", "1"], env={"BEAVER_MC_TEST_ABORT_AFTER_BLOCKS": "3"})
    for cmd in (["analyze", ds], ["report", ds], ["analyze", ds, "--json"]):
        c.case(f"incomplete: {' '.join(cmd[:1] + cmd[2:])}", cmd)
    # Malformed manifest, marker and claim.
    ds = c.dataset("bad-json")
    open(os.path.join(ds, "manifest.json"), "w").write("{ not json")
    for cmd in (["analyze", ds], ["verify", ds], ["run", QUICK, "--out", ds, "--resume", "--quiet"]):
        c.case(f"bad manifest: {cmd[0]}", cmd)
    ds = c.dataset("no-spec")
    m = os.path.join(ds, "manifest.json")
    t = json.load(open(m))
    del t["spec_as_given"]
    json.dump(t, open(m, "w"), indent=2)
    c.case("manifest without spec_as_given: analyze", ["analyze", ds])
    ds = c.dataset("bad-marker")
    open(os.path.join(ds, "_blocks/block-000002.json"), "w").write("[1, 2")
    for cmd in (["analyze", ds], ["verify", ds], ["run", QUICK, "--out", ds, "--resume", "--quiet"]):
        c.case(f"bad marker: {cmd[0]}", cmd)
    ds = c.dataset("bad-claim")
    open(os.path.join(ds, q), "w").write("nope")
    c.case("bad claim: run --resume", ["run", QUICK, "--out", ds, "--resume", "--quiet"])
    ds = c.dataset("spec-edited")
    m = os.path.join(ds, "manifest.json")
    t = json.load(open(m))
    t["spec_as_given"] = t["spec_as_given"].replace("replicates = 8", "replicates = -8")
    json.dump(t, open(m, "w"), indent=2)
    c.case("manifest with a bad spec: analyze", ["analyze", ds])
    # I/O: a stats folder that cannot be made.
    ds = c.dataset("io")
    c.case("analyze --stats-out under /dev/null", ["analyze", ds, "--stats-out", "/dev/null/stats"])
    c.case("report into /dev/null", ["report", ds, "--out", "/dev/null/report"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("binary")
    ap.add_argument("out")
    ap.add_argument("--work", default="/tmp/beaver-mc-capture")
    ap.add_argument("--campaigns", choices=["all", "quick"], default="all")
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(os.path.join(a.work, "bin"))
    # clap names the program after argv[0]: the same name for every binary compared.
    binary = os.path.join(a.work, "bin", "beaver-mc")
    os.symlink(os.path.abspath(a.binary), binary)
    c = Capture(binary, a.work)
    spec_corpus(c, a.campaigns)
    flag_corpus(c)
    check_series_corpus(c)
    dataset_corpus(c)
    with open(a.out, "w") as f:
        f.write("".join(c.records))
    codes = {}
    for r in c.records:
        code = r.split("\nexit ", 1)[1].split("\n", 1)[0]
        codes[code] = codes.get(code, 0) + 1
    print(f"{len(c.records)} cases, exit statuses {dict(sorted(codes.items()))}: {a.out}")
    shutil.rmtree(a.work, ignore_errors=True)


if __name__ == "__main__":
    main()
