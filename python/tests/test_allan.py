"""gyrocal.allan and gyrocal.allan_log: the program's figures, on the real static recording."""
import numpy as np
import pytest

import gyrocal
from conftest import REAL, read_json, run

STATIC = REAL / "static_tinit_449s.csv"


def test_allan_log_is_the_programs_json(work):
    run("allan", "--log", STATIC, "--json", work / "allan.json")
    prog = read_json(work / "allan.json")
    res = gyrocal.allan_log(str(STATIC))
    assert sorted(res) == sorted(prog)
    for name, a in res.items():
        assert a.to_dict() == prog[name], name
        assert np.array_equal(a.adev, prog[name]["adev"]) and np.array_equal(a.tau_s, prog[name]["tau_s"])
    assert res["gx"].unit == "deg/s" and res["ax"].unit == "m/s^2"
    assert res["gx"].terms["angle_random_walk_deg_rth"] == prog["gx"]["angle_random_walk_deg_rth"]


def test_allan_log_other_kinds_and_taus(work):
    run("allan", "--log", STATIC, "--modified", "--taus", "decade", "--json", work / "mod.json")
    prog = read_json(work / "mod.json")
    res = gyrocal.allan_log(str(STATIC), taus="decade", kind="modified")
    for name, a in res.items():
        assert a.to_dict() == prog[name], name
    assert res["gy"].kind == "modified"


def test_allan_of_an_array_agrees_with_the_program():
    log = gyrocal.read_log(str(STATIC))
    ref = gyrocal.allan_log(str(STATIC))["gx"]
    a = gyrocal.allan(log.gx, ref.rate_hz)
    assert np.array_equal(a.tau_s, ref.tau_s)
    assert np.max(np.abs(a.adev / ref.adev - 1)) < 1e-12
    assert np.max(np.abs(a.adev_high / ref.adev_high - 1)) < 1e-12
    assert np.array_equal(a.edf, ref.edf) and np.array_equal(a.noise_alpha, ref.noise_alpha)
    for key, v in ref.terms.items():
        if isinstance(v, float):
            assert a.terms[key] == pytest.approx(v, rel=1e-9), key
    acc = gyrocal.allan(log.az, ref.rate_hz, accelerometer=True)
    assert acc.unit == "m/s^2"


def test_allan_kinds_and_spacings():
    rng = np.random.default_rng(7)
    x = rng.standard_normal(20000)
    octave = gyrocal.allan(x, 100.0)
    assert len(octave.tau_s) == 14 and octave.tau_s[0] == pytest.approx(0.01)
    # white noise: sigma(tau0) = sd, slope -1/2
    assert octave.adev[0] == pytest.approx(1.0, rel=0.03)
    assert octave.adev[8] * np.sqrt(octave.tau_s[8] / octave.tau_s[0]) == pytest.approx(octave.adev[0], rel=0.2)
    assert np.all(octave.adev_low < octave.adev) and np.all(octave.adev < octave.adev_high)
    assert len(gyrocal.allan(x, 100.0, taus="decade").tau_s) < 14
    assert len(gyrocal.allan(x, 100.0, taus=20).tau_s) > 14
    plain, mod = gyrocal.allan(x, 100.0, kind="plain"), gyrocal.allan(x, 100.0, kind="modified")
    assert plain.kind == "plain" and mod.kind == "modified"
    assert plain.adev[0] == pytest.approx(octave.adev[0], rel=1e-3) and mod.adev[3] < octave.adev[3]
    assert gyrocal.allan(x.astype(np.float32), 100.0).adev[0] == pytest.approx(octave.adev[0], rel=1e-6)


def test_allan_refuses_bad_input():
    x = np.zeros(1000)
    with pytest.raises(gyrocal.Error, match="kind"):
        gyrocal.allan(x, 100.0, kind="hadamard")
    with pytest.raises(gyrocal.Error, match="rate_hz"):
        gyrocal.allan(x, 0.0)
    with pytest.raises(gyrocal.Error, match="one-dimensional"):
        gyrocal.allan(np.zeros((10, 3)), 100.0)
    with pytest.raises(gyrocal.Error, match="taus|octave"):
        gyrocal.allan(x, 100.0, taus="weekly")
    with pytest.raises(gyrocal.Error, match="64"):
        gyrocal.allan(np.zeros(10), 100.0)
    y = np.ones(1000)
    y[41] = np.inf
    with pytest.raises(gyrocal.Error) as e:
        gyrocal.allan(y, 100.0)
    assert e.value.line == 42
    with pytest.raises(gyrocal.Error, match="no-such"):
        gyrocal.allan_log("/no-such.csv")
