"""Study files for the tests, written into a folder: ``write(tmp_path, text)``."""

from __future__ import annotations

from pathlib import Path

MONTE_CARLO = """
[study]
model = "full"
seed = 7
samples = 24
t_final = 1.0
dt = 0.01
thrust = "case2"
chunk = 5
[vary]
"hydrodynamics.cd_axial" = { normal = [0.3, 0.03] }
"hydrodynamics.added_mass" = { uniform = [0.9, 1.1], relative = true }
"thrust" = { choice = [[14, 14, 22, 22], [14, 21, 33, 22]] }
[record]
summary = ["final_pose", "max_pitch", "speed", "energy", "effort", "distance"]
"""


def write(folder: Path, text: str, name: str = "study.toml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path
