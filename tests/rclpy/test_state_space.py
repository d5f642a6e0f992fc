"""The README's python-control example runs as written on the state space that
`slosh modes --state-space` writes, its Bode magnitude peaks at the natural frequencies, and
python-control's zero-order hold equals `--discrete` (issue 16). No DDS here; it lives beside
the other Python tests so that it runs in the same venv."""

import json
import pathlib
import re
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SLOSH = ROOT / "target" / "release" / "slosh"
CONFIG = ROOT / "config" / "molin_roll.yaml"


def readme_example():
    text = (ROOT / "README.md").read_text()
    m = re.search(r"```python\n(# README example: Bode magnitude.*?)```", text, re.S)
    assert m, "the README's state-space example is missing"
    return m.group(1)


def write_state_space(folder, *extra):
    out = folder / "molin_ss.json"
    subprocess.run([str(SLOSH), "modes", str(CONFIG), "--state-space", str(out), *extra], check=True,
                   capture_output=True, timeout=120)
    return json.loads(out.read_text())


def test_readme_example_runs_and_peaks_at_the_natural_frequencies(tmp_path, monkeypatch):
    ss = write_state_space(tmp_path)
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(readme_example(), "README.md", "exec"), scope)
    png = tmp_path / "bode.png"
    assert png.stat().st_size > 10_000
    w, mag = scope["w"], np.abs(scope["h"])
    step = w[1] - w[0]
    peaks = [w[i] for i in range(1, len(w) - 1) if mag[i] > mag[i - 1] and mag[i] >= mag[i + 1]]
    # every n = 1 and n = 3 mode inside the plotted band shows as a peak within two grid steps
    expected = [m["omega"] for m in ss["modes"] if m["n"] in (1, 3) and w[0] < m["omega"] < w[-1]]
    assert len(expected) == 5
    for omega in expected:
        nearest = min(peaks, key=lambda p: abs(p - omega))
        assert abs(nearest - omega) <= 2 * step, (omega, nearest)
    # the static gain per radian of gravity tilt: the Neumann solution with tension at the wall
    # probe, (x − L/2) + e^{k_c (|x − L/2| − L/2)} / k_c with k_c = √(gΔρ/σ) (forced.rs)
    static = np.real(scope["sys"](0j)[scope["y"], scope["col"]["roll"]])
    kc = np.sqrt(9.81 * (1000.0 - 780.0) / 0.0727)
    assert static == pytest.approx((0.02 - 0.54) + np.exp(kc * (0.52 - 0.54)) / kc, rel=1e-9)

def test_python_control_zero_order_hold_equals_discrete(tmp_path):
    import control

    cont = write_state_space(tmp_path)
    disc = write_state_space(tmp_path, "--discrete", "0.01")
    assert disc["time_domain"] == "discrete" and disc["dt"] == pytest.approx(0.01, rel=0, abs=0)
    ref = control.c2d(control.ss(cont["A"], cont["B"], cont["C"], cont["D"]), 0.01, method="zoh")
    np.testing.assert_allclose(np.array(disc["A"]), ref.A, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.array(disc["B"]), ref.B, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(np.array(disc["D"]), np.array(cont["D"]), rtol=0, atol=0)
    names = [s["name"] for s in cont["inputs"]]
    assert names == ["sway_acceleration", "heave_acceleration", "roll", "roll_rate", "roll_acceleration"]
    assert all(s["unit"] for s in cont["outputs"] + cont["states"])
