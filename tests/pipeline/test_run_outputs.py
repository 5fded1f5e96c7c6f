"""optimize/verify/view arguments and the output folder (issue 26): bad arguments are refused
with exit 2 before any work, a read-only parent is found before the run, a user's own file in an
earlier output folder is never deleted without --force, SIGTERM leaves no temporary folder, and
output folders get the usual permissions. The optimizer is replaced by the stored real plan
(tests/pipeline/data) where only the writing is under test."""
import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robocell.cli import main

ROOT = Path(__file__).resolve().parents[2]
PLAN = Path(__file__).resolve().parent / "data" / "example-station-plan.json"
STATION = ROOT / "examples" / "station.yaml"


class _Result:
    def __init__(self, plan):
        self.plan = plan


@pytest.fixture
def fake_optimize(monkeypatch):
    """robocell.pipeline.optimize.optimize -> the stored plan (counts the calls)."""
    import robocell.pipeline.optimize as opt
    calls = []

    def fake(station, **kw):
        calls.append(kw)
        plan = json.loads(PLAN.read_text())
        plan["seconds"] = 0.0
        plan["stages"] = [s for s in plan["stages"] if s["name"] != "export"]
        return _Result(plan)
    monkeypatch.setattr(opt, "optimize", fake)
    return calls


@pytest.mark.parametrize("args", [
    ["--time-limit", "inf"], ["--time-limit", "nan"], ["--time-limit", "0"], ["--time-limit", "-5"],
    ["--time-limit", "x"], ["--seed", "-1"], ["--seed", "1e3"], ["--runs", "0"], ["--runs", "-3"],
    ["--perturbation", "nan"], ["--perturbation", "2"],
])
def test_bad_optimize_arguments_refused_before_work(tmp_path, capsys, fake_optimize, args):
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as exc:
        main(["optimize", "cell-2r", "--out", str(out), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and args[0] in err
    assert not fake_optimize and not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("port", ["-1", "0", "70000", "http"])
def test_view_port_refused(tmp_path, capsys, port):
    with pytest.raises(SystemExit) as exc:
        main(["view", str(tmp_path), "--port", port])
    assert exc.value.code == 2
    assert "--port" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_parent_found_before_the_run(tmp_path, capsys, fake_optimize):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        assert main(["optimize", str(STATION), "--out", str(parent / "out")]) == 2
    finally:
        parent.chmod(0o755)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err
    assert not fake_optimize


def test_unwritable_parent_found_before_the_run(tmp_path, capsys, fake_optimize):
    """(also as root:) a parent that is a file cannot hold the output folder."""
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["optimize", str(STATION), "--out", str(f / "out")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert not fake_optimize and f.read_text() == "x"


def test_outputs_replace_only_robocell_files(tmp_path, capsys, fake_optimize):
    out = tmp_path / "out"
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet"]) == 0
    assert (out / "plan.json").exists() and (out / ".robocell-outputs").exists()
    # normal permissions (0777 minus the umask), not mkdtemp's 0700
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~umask
    # the station's name, not the file path, in the programs
    mod = next((out / "programs").glob("*.mod")).read_text()
    assert "station example-2r" in mod and str(STATION) not in mod
    # a second run replaces an output folder holding only robocell's files
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet"]) == 0
    # ... but not one with a file of the user's
    (out / "my-notes.txt").write_text("keep me")
    capsys.readouterr()
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "my-notes.txt" in err and "--force" in err and err.count("\n") == 1
    assert (out / "my-notes.txt").read_text() == "keep me"
    assert len(fake_optimize) == 2          # refused before the work
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet", "--force"]) == 0
    assert not (out / "my-notes.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]      # no temporary folder left


def test_old_output_folder_without_manifest(tmp_path, capsys, fake_optimize):
    out = tmp_path / "out"
    (out / "programs").mkdir(parents=True)
    (out / "plan.json").write_text("{}")
    (out / "programs" / "R1.mod").write_text("MODULE R1")
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet"]) == 0
    (out / ".robocell-outputs").unlink()
    (out / "programs" / "mine.py").write_text("print(1)")
    assert main(["optimize", str(STATION), "--out", str(out), "--quiet"]) == 2
    assert (out / "programs" / "mine.py").exists()


def test_progress_lines_when_not_a_terminal(capsys, monkeypatch):
    from robocell import progress
    monkeypatch.delenv("ROBOCELL_PROGRESS", raising=False)
    monkeypatch.setattr(progress, "PLAIN_AFTER", 0.05)
    with progress.stage("quick"):
        pass
    assert capsys.readouterr().err == ""          # a quick stage prints nothing
    with progress.stage("slow"):
        time.sleep(0.2)
    err = capsys.readouterr().err
    assert "[robocell] slow ..." in err and "slow done in" in err
    with progress.quiet():
        with progress.stage("silenced"):
            time.sleep(0.2)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("ROBOCELL_PROGRESS", "0")
    with progress.stage("off"):
        time.sleep(0.2)
    assert capsys.readouterr().err == ""


def test_sigterm_leaves_no_temporary_folder(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), ROBOCELL_PROGRESS="1")
    proc = subprocess.Popen([sys.executable, "-m", "robocell.cli", "optimize", "cell-2r", "--out",
                             str(tmp_path / "out"), "--time-limit", "30"],
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env, text=True)
    try:
        # wait until the run has started its work (the temporary folder exists)
        deadline = time.time() + 60
        while time.time() < deadline and not any(tmp_path.iterdir()):
            time.sleep(0.1)
        assert any(p.name.startswith(".out-") for p in tmp_path.iterdir())
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
