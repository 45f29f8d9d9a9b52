"""``cpscene solve`` / ``cpscene demo``: exit codes, messages, atomic outputs.

Most tests run ``cpscene.cli.main`` in-process; the solver is replaced by a fake where the
test is about the command, not the search. ``test_e2e_*`` run the real pipeline (house ->
prepare -> CP-SAT -> exporters) in a subprocess: a one-room house, and the full demo (the
README's run command, about 10 s).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_export import solved

from cpscene.cli import main
from cpscene.errors import DataError
from cpscene.export import OUTPUT_FILES

TINY = {"name": "tiny", "rooms": [{"id": "bath", "labels": ["bathroom"],
                                   "polygon": [[0, 0], [2.4, 0], [2.4, 2.2], [0, 2.2]]}]}


@pytest.fixture
def house(tmp_path: Path) -> Path:
    p = tmp_path / "tiny.json"
    p.write_text(json.dumps(TINY))
    return p


def _fake_result(status: str, **kw: object) -> object:
    from cpscene.solve import Result

    if status in ("proven_optimal", "feasible"):
        p, scene, _ = solved()
        from cpscene.verify import evaluate

        ev = evaluate(p, scene)
        return Result(status=status, g_exact=ev.g, terms=dict(ev.terms), certified_lower_bound=ev.g - 1e-3,
                      gap_abs=1e-3, gap_rel=1e-3, time_s=0.1, scene=scene, evaluation=ev, problem=p,
                      cpsat_status="OPTIMAL")
    return Result(status=status, time_s=0.1, **kw)  # type: ignore[arg-type]


@pytest.fixture
def fake_solve(monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    import cpscene.solve

    calls: list[dict[str, object]] = []

    def install(result: object | Exception) -> list[dict[str, object]]:
        def fake(house: object, style: object = None, formulation: object = None, params: object = None,
                 **kw: object) -> object:
            calls.append({"house": house, "style": style, "params": params})
            if isinstance(result, Exception):
                raise result
            return result

        monkeypatch.setattr(cpscene.solve, "solve", fake)
        return calls

    return install


def _outputs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


# ------------------------------------------------------------------ success paths
def test_solve_writes_all_outputs_and_prints_a_summary(house: Path, tmp_path: Path, fake_solve, capsys) -> None:  # type: ignore[no-untyped-def]
    calls = fake_solve(_fake_result("proven_optimal"))
    out = tmp_path / "out"
    rc = main(["solve", str(house), "--style", "sample:coffee", "-t", "7", "--seed", "3", "-o", str(out)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert _outputs(out) == sorted(OUTPUT_FILES)
    assert "proven_optimal" in cap.out and str(out) in cap.out
    assert cap.err == ""  # quiet when stderr is not a terminal
    params = calls[0]["params"]
    # -t is the wall clock of the command: the solve gets what reading the inputs and the time kept
    # for writing the outputs leave of the 7 s
    assert 3.0 < params.time_limit_s < 7.0 and params.seed == 3 and params.mode == "sequential"  # type: ignore[attr-defined]
    doc = json.loads((out / "scene.json").read_text())
    assert doc["house"]["status"] == "proven_optimal"
    assert doc["house"]["parameters"]["time_limit_s"] == 7.0


def test_solve_json_prints_the_result(house: Path, tmp_path: Path, fake_solve, capsys) -> None:  # type: ignore[no-untyped-def]
    fake_solve(_fake_result("feasible"))
    out = tmp_path / "o"
    assert main(["solve", str(house), "-s", "sample:coffee", "--json", "-o", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "feasible" and data["g_exact"] is not None
    assert set(data["outputs"]) == set(OUTPUT_FILES)


def test_demo_uses_the_packaged_house(tmp_path: Path, fake_solve, capsys) -> None:  # type: ignore[no-untyped-def]
    calls = fake_solve(_fake_result("proven_optimal"))
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out), "-t", "5"]) == 0
    assert _outputs(out) == sorted(OUTPUT_FILES)
    assert calls[0]["style"] == "sample:coffee"
    assert calls[0]["house"].name == "two-bedroom"  # type: ignore[attr-defined]
    assert "plan.png" in capsys.readouterr().out


# ------------------------------------------------------------------ failures of the solve
@pytest.mark.parametrize(
    ("result", "code", "needle"),
    [
        (_fake_result("infeasible", explanation=("room 'bath': toilet does not fit",)), 3, "toilet does not fit"),
        (_fake_result("unknown", cpsat_status="UNKNOWN"), 4, "no answer found within the time limit"),
        (DataError("packaged catalog is corrupt"), 5, "catalog is corrupt"),
    ],
)
def test_solver_outcomes_map_to_exit_codes(house: Path, tmp_path: Path, fake_solve, capsys,  # type: ignore[no-untyped-def]
                                           result: object, code: int, needle: str) -> None:
    fake_solve(result)
    out = tmp_path / "out"
    rc = main(["solve", str(house), "-s", "sample:coffee", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == code
    assert needle in err and "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.json"]


def test_an_export_failure_leaves_no_partial_output(house: Path, tmp_path: Path, fake_solve,  # type: ignore[no-untyped-def]
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import cpscene.export as export

    fake_solve(_fake_result("proven_optimal"))

    def boom(*_a: object, **_k: object) -> bytes:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "plan_files", boom)
    out = tmp_path / "out"
    with pytest.raises(OSError):
        main(["solve", str(house), "-s", "sample:coffee", "-o", str(out)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.json"]


# ------------------------------------------------------------------ bad input matrix
def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


BAD_INPUTS = [
    # (id, house text or None for the good house, extra args, message fragment)
    ("malformed-json", '{"name": "x", "rooms": [', [], "malformed JSON at line"),
    ("schema-error", json.dumps({"name": "x", "rooms": [{"id": "a", "labels": ["bathroom"], "polygon": [[0, 0], [1, 0]]}]}),
     [], "$.rooms[0].polygon"),
    ("unknown-room-type", json.dumps({"name": "x", "rooms": [{"id": "a", "labels": ["ballroom"],
                                                              "polygon": [[0, 0], [1, 0], [1, 1]]}]}),
     [], "known room types: kitchen, living_room, bedroom, bathroom"),
    ("missing-house", None, ["MISSING"], "cannot read house file"),
    ("missing-image", None, ["-s", "IMGDIR/nope.png"], "no such image file"),
    ("unreadable-image", None, ["-s", "IMGDIR/fake.png"], "not a readable image"),
    ("unknown-sample", None, ["-s", "sample:nosuch"], "unknown scikit-image sample"),
    ("no-style", None, ["-s", None], "no style reference"),
    ("output-under-a-file", None, ["-o", "IMGDIR/fake.png/out"], "is a file, not a folder"),
    ("output-parent-missing", None, ["-o", "IMGDIR/missing/out"], "does not exist"),
    ("zero-time-limit", None, ["-t", "0"], "time limit must be a positive number"),
    ("negative-time-limit", None, ["-t", "-5"], "time limit must be a positive number"),
    ("zero-workers", None, ["-w", "0"], "workers must be at least 1"),
    ("unknown-formulation", None, ["-f", "nosuch"], "unknown formulation 'nosuch'"),
]


@pytest.mark.parametrize(("house_text", "extra", "needle"), [b[1:] for b in BAD_INPUTS], ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_exits_2_with_one_clear_message(tmp_path: Path, fake_solve, capsys,  # type: ignore[no-untyped-def]
                                                  house_text: str | None, extra: list[str | None],
                                                  needle: str) -> None:
    calls = fake_solve(_fake_result("proven_optimal"))
    work = tmp_path / "work"
    work.mkdir()
    (work / "fake.png").write_text("not an image")
    house = _write(work, "house.json", house_text if house_text is not None else json.dumps(TINY))
    args = {"-s": "sample:coffee", "-o": str(tmp_path / "out")}
    positional = house
    it = iter(extra)
    for key in it:
        if key == "MISSING":
            positional = str(work / "missing.json")
            continue
        value = next(it)
        args[key] = value.replace("IMGDIR", str(work)) if isinstance(value, str) else value  # type: ignore[assignment]
    argv = ["solve", positional]
    for k, v in args.items():
        if v is not None:
            argv += [k, v]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err
    assert err.count("cpscene: error:") == 1 and "Traceback" not in err
    assert calls == []  # refused before solving
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in work.iterdir()) == ["fake.png", "house.json"]


def test_bad_option_value_is_an_argparse_error(house: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(house), "-s", "sample:coffee", "-t", "soon"])
    assert exc.value.code == 2
    assert "invalid float value: 'soon'" in capsys.readouterr().err


# ------------------------------------------------------------------ end to end (real solver)
def _cli(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parent.parent) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "cpscene.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_e2e_solve_one_room_house(house: Path, tmp_path: Path) -> None:
    """Real pipeline: house -> prepare -> CP-SAT -> exporters, in a subprocess."""
    proc = _cli("solve", str(house), "--style", "sample:coffee", "-t", "20", "-o", "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] in ("proven_optimal", "optimal_within_gap", "feasible")
    out = tmp_path / "out"
    assert _outputs(out) == sorted(OUTPUT_FILES)
    doc = json.loads((out / "scene.json").read_text())
    assert doc["house"]["g"] == pytest.approx(data["g_exact"], abs=1e-9)
    from cpscene.export.scene_json import load_schema
    from cpscene.export.schema_check import validation_errors

    assert validation_errors(doc, load_schema()) == []
    assert doc["house"]["style"] == "sample:coffee"
    assert proc.stderr == ""  # no progress output without a terminal
    # scene.json is a scene the verifier reads: same exact G against the house (with its style)
    styled = tmp_path / "styled.json"
    styled.write_text(json.dumps({**TINY, "style": "sample:coffee"}))
    ver = _cli("verify", str(styled), str(out / "scene.json"), "--json", cwd=tmp_path)
    assert ver.returncode == 0, ver.stderr
    assert json.loads(ver.stdout)["g"] == pytest.approx(doc["house"]["g"], abs=1e-9)


def test_e2e_paper_formulation_solves_and_verifies_to_the_printed_g(tmp_path: Path) -> None:
    """`--formulation paper` (the palette extracted from the furnished room) end to end: the solve
    prints a G and an honest certificate, and `cpscene verify` re-scores the scene.json under the
    formulation it records to that G, every claim holding (exit 0)."""
    two = {"name": "two", "style": "sample:coffee", "rooms": [
        TINY["rooms"][0], {"id": "bed", "labels": ["bedroom"], "polygon": [[2.4, 0], [6, 0], [6, 3.5], [2.4, 3.5]]}]}
    house = tmp_path / "two.json"
    house.write_text(json.dumps(two))
    proc = _cli("solve", str(house), "--formulation", "paper", "-t", "4", "-o", "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] in ("proven_optimal", "feasible")
    assert any("extracted" in line for line in data["explanation"])
    doc = json.loads((tmp_path / "out" / "scene.json").read_text())
    assert doc["house"]["formulation_values"]["g3"]["matching"] == "extracted"
    assert all(1 <= len(r["objective"]["room_palette"]) <= 5 for r in doc["rooms"])
    from cpscene.export.scene_json import load_schema
    from cpscene.export.schema_check import validation_errors

    assert validation_errors(doc, load_schema()) == []
    ver = _cli("verify", str(house), str(tmp_path / "out" / "scene.json"), "--json", cwd=tmp_path)
    assert ver.returncode == 0, ver.stdout + ver.stderr
    out = json.loads(ver.stdout)
    assert out["formulation"] == "paper"
    assert out["g"] == pytest.approx(data["g_exact"], rel=1e-12)


def test_e2e_bad_input_in_a_subprocess_has_no_traceback(tmp_path: Path) -> None:
    bad = _write(tmp_path, "bad.json", "{ nope")
    proc = _cli("solve", bad, "--style", "sample:coffee", "-o", "out", cwd=tmp_path)
    assert proc.returncode == 2
    assert "malformed JSON" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_e2e_demo(tmp_path: Path) -> None:
    """The README's run command: `cpscene demo` in a subprocess writes all four outputs with a
    certified answer (about 10-25 s)."""
    import json

    proc = _cli("demo", "-o", "demo", "--time-limit", "20", cwd=tmp_path, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert _outputs(tmp_path / "demo") == sorted(OUTPUT_FILES)
    doc = json.loads((tmp_path / "demo" / "scene.json").read_text(encoding="utf-8"))
    assert doc["house"]["status"] in ("proven_optimal", "optimal_within_gap", "feasible")
    assert doc["house"]["certified_lower_bound"] <= doc["house"]["g"]
    # the arrangement stage ran (a room it cannot arrange in time keeps the indicative packing)
    assert doc["arrangement"] in ("solved", "partial")
    assert not [v for v in doc["house"]["violations"] if v["code"].startswith("layout_")]


def test_fake_result_is_a_real_result() -> None:
    from cpscene.solve import Result

    r = _fake_result("proven_optimal")
    assert isinstance(r, Result) and dataclasses.is_dataclass(r) and r.feasible  # type: ignore[attr-defined]


def test_ctrl_c_before_an_answer_writes_nothing(house: Path, tmp_path: Path, monkeypatch,  # type: ignore[no-untyped-def]
                                               capsys) -> None:
    import signal
    import threading

    import cpscene.solve

    def slow(house: object, *a: object, **kw: object) -> object:
        # the user presses Ctrl-C: a real SIGINT (interrupt_main does not wake the wait below,
        # so the test sat out all 20 s)
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
        threading.Event().wait(20)
        raise AssertionError("not interrupted")

    monkeypatch.setattr(cpscene.solve, "solve", slow)
    out = tmp_path / "out"
    rc = main(["solve", str(house), "-s", "sample:coffee", "-o", str(out)])
    assert rc == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()
