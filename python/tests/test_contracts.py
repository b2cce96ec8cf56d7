"""The JSON contracts (docs/schemas/) and the report's verdict table against the
stats/ tables it is drawn from."""

from __future__ import annotations

import html.parser
import json

import jsonschema
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import beaver_mc as bm
from conftest import ROOT, SMALL, run_cli

TWINS = SMALL.replace("[integrator]", '[operating_point]\nmodel = ["nonlinear", "linear"]\n[integrator]')


def schema(name: str) -> dict:
    s = json.loads((ROOT / "docs" / "schemas" / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(s)
    return s


@pytest.fixture(scope="module")
def twins(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("twins")
    spec = d / "twins.toml"
    spec.write_text(TWINS)
    run_cli(cli, "run", str(spec), "--out", str(d / "ds"), "--quiet")
    run_cli(cli, "report", str(d / "ds"), check=False)
    return d / "ds"


def test_analyze_json_follows_its_schema(cli, twins):
    out = run_cli(cli, "analyze", str(twins), "--json", "--no-stats", check=False)
    doc = json.loads(out.stdout)
    assert doc["departures"], "the linear twins give departures to check"
    jsonschema.validate(doc, schema("analysis"))
    jsonschema.validate(bm.open(twins).analyze().to_dict(), schema("analysis"))
    # The schema is not vacuous: a verdict's check without its SE, or a wrong kind,
    # is refused.
    bad = json.loads(out.stdout)
    first = next(r for r in bad["results"] if r["verdict"])
    del first["verdict"]["checks"][0]["se"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema("analysis"))
    bad = json.loads(out.stdout)
    bad["results"][0]["kind"] = "gusty"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema("analysis"))


def test_verify_json_follows_its_schema(cli, twins, tmp_path):
    ok = json.loads(run_cli(cli, "verify", str(twins), "--json").stdout)
    jsonschema.validate(ok, schema("verify"))
    assert ok["intact"] and not ok["problems"]
    import shutil

    d = tmp_path / "damaged"
    shutil.copytree(twins, d)
    with open(d / "psd" / "part-000001.parquet", "ab") as f:
        f.write(b"x")
    (d / "runs" / "part-000077.parquet").write_bytes(b"stray")
    p = run_cli(cli, "verify", str(d), "--json", check=False)
    assert p.returncode == 1
    damaged = json.loads(p.stdout)
    jsonschema.validate(damaged, schema("verify"))
    assert not damaged["intact"] and len(damaged["problems"]) >= 2


class _Table(html.parser.HTMLParser):
    """The rows of the report's verdict table (the one whose header has 'verdict')."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[tuple[str, dict]]]] = []
        self.row: list[tuple[str, dict]] | None = None
        self.cell: list[str] | None = None
        self.attrs: dict = {}

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.row = []
        elif tag in ("td", "th"):
            self.cell, self.attrs = [], dict(attrs)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None and self.row is not None:
            self.row.append(("".join(self.cell).strip(), self.attrs))
            self.cell = None
        elif tag == "tr" and self.row is not None:
            self.tables[-1].append(self.row)
            self.row = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def test_every_verdict_of_stats_is_in_the_report_with_its_value(twins):
    parser = _Table()
    parser.feed((twins / "report" / "index.html").read_text())
    table = next(t for t in parser.tables if t and t[0][-1][0] == "verdict")
    header = [h for h, _ in table[0]]
    html_rows = {}
    for row in table[1:]:
        key = (int(row[0][0]), row[1][0], row[2][0])
        html_rows[key] = {header[i]: row[i] for i in range(5, min(len(row), len(header)))}
    v = pq.read_table(twins / "stats" / "verdicts.parquet").to_pylist()
    seen = 0
    for r in v:
        if r["verdict"] == "info" or r["statistic"] == "overall":
            continue
        cells = html_rows[(r["cell_index"], r["channel"], r["kind"])]
        text, attrs = cells[r["statistic"]]
        value = float(text.split("±")[0].replace("–", "nan"))
        assert value == pytest.approx(r["value"], abs=5e-5), (r, text)
        assert attrs["class"] == r["verdict"], (r, attrs)
        assert float(attrs["title"].split()[1]) == pytest.approx(r["limit"], abs=5e-5)
        if "±" in text:
            assert float(text.split("±")[1]) == pytest.approx(r["se"], abs=5e-5)
        seen += 1
    overall = [r for r in v if r["statistic"] == "overall"]
    for r in overall:
        cells = html_rows[(r["cell_index"], r["channel"], r["kind"])]
        assert cells["verdict"][0] == r["verdict"].upper()
    assert seen > 50 and overall
