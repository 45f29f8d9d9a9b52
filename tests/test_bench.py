"""cpscene bench end to end on two small instances, solu parsing and generator determinism."""

from __future__ import annotations

import csv
import filecmp
import importlib.util
import math
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpscene.bench import SoluEntry, format_solu, parse_solu, performance_profile, shifted_geomean
from cpscene.cli import main
from cpscene.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


def _generator():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("cpscene_instances_generate", ROOT / "instances" / "generate.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_bench_two_small_instances(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    files = [str(ROOT / "instances" / "s" / "s04.json"), str(ROOT / "instances" / "s" / "s06.json")]
    code = main(["bench", *files, "--methods", "cpsat,greedy", "--time-limit", "5", "--seed", "0",
                 "--workers", "1", "-o", str(out), "--quiet"])
    assert code == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert {(r["instance"], r["method"]) for r in rows} == {(i, m) for i in ("s04", "s06") for m in ("cpsat", "greedy")}
    for r in rows:
        assert r["g_exact"], f"{r['instance']} {r['method']}: no answer ({r['status']}: {r['explanation']})"
    g = {(r["instance"], r["method"]): float(r["g_exact"]) for r in rows}
    for inst in ("s04", "s06"):
        assert g[(inst, "cpsat")] <= g[(inst, "greedy")] + 1e-9
        trace = list(csv.DictReader((out / "runs" / f"{inst}__cpsat.csv").open()))
        assert trace and math.isclose(float(trace[-1]["g_exact"]), g[(inst, "cpsat")])
    for r in rows:
        assert float(r["peak_rss_mb"]) > 10
    md = (out / "summary.md").read_text()
    assert md.startswith("| instance | method | status | g_exact | certified_lower_bound | gap | time_s | peak_rss_mb |")
    assert (out / "environment.json").exists() and (out / "plots" / "profile_g.png").exists()


def test_bench_refuses_unknown_method(tmp_path: Path) -> None:
    f = str(ROOT / "instances" / "s" / "s01.json")
    assert main(["bench", f, "--methods", "cpsat,magic", "--seed", "0", "-o", str(tmp_path)]) == 2


def test_generator_is_deterministic(tmp_path: Path) -> None:
    gen = _generator()
    idx = [f.name for f in gen.FAMILIES].index("m")
    fam = gen.FAMILIES[idx]
    made = gen.generate_family(fam, tmp_path / "m", idx)
    made.append(gen.write_readme(fam, tmp_path / "m", idx, made))
    assert len(made) == fam.count + 1
    for p in made:
        assert filecmp.cmp(p, ROOT / "instances" / "m" / p.name, shallow=False), p.name


def test_parse_solu() -> None:
    text = "# header\n=opt= a 0.5\n=bestdual= a 0.5\n=best= b 1.25  # comment\n=bestdual= b 0.75\n=inf= c\n=unkn= d\n"
    e = parse_solu(text)
    assert (e["a"].kind, e["a"].value, e["a"].bestdual) == ("opt", 0.5, 0.5)
    assert (e["b"].kind, e["b"].value, e["b"].bestdual) == ("best", 1.25, 0.75)
    assert e["c"].kind == "inf" and e["c"].value is None
    assert e["d"].kind == "unkn"
    assert parse_solu(format_solu(e)) == e


@pytest.mark.parametrize("bad, where", [
    ("=opt= a\n", "solu:1"),
    ("=best= a x\n", "solu:1"),
    ("=opt= a 1\n=best= a 2\n", "solu:2"),
    ("=optimal= a 1\n", "solu:1"),
    ("=best= a nan\n", "solu:1"),
])
def test_parse_solu_errors(bad: str, where: str) -> None:
    with pytest.raises(InputError) as exc:
        parse_solu(bad)
    assert exc.value.path == where


@settings(max_examples=25, deadline=None)
@given(st.dictionaries(st.from_regex(r"[a-z][a-z0-9_-]{0,8}", fullmatch=True),
                       st.tuples(st.sampled_from(["opt", "best", "inf", "unkn"]),
                                 st.floats(-1e6, 1e6, allow_nan=False), st.booleans()),
                       max_size=6))
def test_solu_round_trip(d: dict[str, tuple[str, float, bool]]) -> None:
    entries = {
        n: SoluEntry(n, k, v if k in ("opt", "best") else None, (v - 1.0) if (dual and k != "inf") else None)
        for n, (k, v, dual) in d.items()
    }
    assert parse_solu(format_solu(entries)) == entries


def test_performance_profile_and_geomean() -> None:
    prof = performance_profile({"a": [1.0, 2.0, math.inf], "b": [1.0, 1.0, 1.0]}, [1.0, 2.0, 100.0])
    assert prof["a"] == [pytest.approx(1 / 3), pytest.approx(2 / 3), pytest.approx(2 / 3)]
    assert prof["b"] == [1.0, 1.0, 1.0]
    assert shifted_geomean([1.0, 3.0], shift=1.0) == pytest.approx(math.sqrt(2 * 4) - 1)
    assert shifted_geomean([]) is None


def test_write_rows_csv_writes_header_and_rows_atomically(tmp_path: Path) -> None:
    from cpscene.bench.files import write_rows_csv

    out = tmp_path / "sub" / "t.csv"
    write_rows_csv(out, [{"a": 1, "b": None}, {"a": 2, "b": "x"}])
    assert list(csv.DictReader(out.open(encoding="utf-8"))) == [{"a": "1", "b": ""}, {"a": "2", "b": "x"}]
    write_rows_csv(out, [{"a": 3, "b": 4}])
    assert list(csv.DictReader(out.open(encoding="utf-8"))) == [{"a": "3", "b": "4"}]
    assert not [p for p in out.parent.iterdir() if p != out]  # no temp file left behind
