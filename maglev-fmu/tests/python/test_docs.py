"""The FMPy example of docs/fmu.md runs as it is written."""

import os
import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))


def test_the_fmpy_example_of_the_guide_runs(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "fmu.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    done = subprocess.run(
        [MAGLEV, "fmu", str(ROOT / "scenarios" / "straight-ride.json"), "--out", "plant.fmu"],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "docs/fmu.md", "exec"), {})
    assert "air gap 1." in capsys.readouterr().out
