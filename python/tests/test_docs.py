"""The walk-through of docs/python.md runs as it is written, from the repository's root, and
draws its figure."""

import os
import re

from conftest import ROOT


def test_the_walk_through_of_the_guide_runs(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs/python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 6
    # From the repository's root as the guide says, but with the figure written elsewhere.
    for folder in ("scenarios", "geometry", "studies"):
        os.symlink(ROOT / folder, tmp_path / folder)
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/python.md, block {i + 1}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "generated" in out and "-9.81" in out
    assert "105.0" in out  # the vehicle and its load
    assert "controller.set_point - set point 0.01 m must lie between the stops" in out
    assert namespace["run"].status == "completed"
    assert namespace["lin"].unstable_eigenvalues().size >= 1
    assert list(namespace["results"]["load_mass"]) == [0.0, 50.0, 100.0]
    assert not namespace["terminated"] and namespace["info"]["time"] > 1.99
    figure = tmp_path / "straight-ride-air-gaps.png"
    assert figure.stat().st_size > 10_000
    (ROOT / "target").mkdir(exist_ok=True)
    figure.replace(ROOT / "target/python-walk-through.png")  # to look at
