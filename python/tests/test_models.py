"""gyrocal.simulate, segment, fit, fit_procedure and Model: the same results as the program."""
import subprocess

import numpy as np
import pytest

import gyrocal
from conftest import REAL, read_csv, read_json, run

MODELS = [("linear", {}, []), ("linear-asym", {}, []), ("poly", {"degree": 3}, ["--degree", 3]),
          ("table", {}, []), ("nn", {"restarts": 1, "epochs": 300}, ["--restarts", 1, "--epochs", 300, "--no-plots"])]


def test_simulate_gives_the_programs_log(rate_table):
    log = gyrocal.simulate(str(rate_table / "plan.json"), device="paper", seed=3)
    prog = read_csv(rate_table / "log.csv")
    assert log.names == list(prog)
    for name in log.names:
        assert np.array_equal(log[name], prog[name]), name
    again = gyrocal.simulate(read_json(rate_table / "plan.json"), seed=3)
    assert np.array_equal(again.gx, log.gx)
    other = gyrocal.simulate(str(rate_table / "plan.json"), seed=4)
    assert not np.array_equal(other.gx, log.gx)
    still = gyrocal.simulate(static_hours=0.01, device="mpu6050")
    assert len(still) == pytest.approx(36 * still.rate_hz, abs=2)


def test_simulate_a_hand_held_procedure(work):
    run("plan", "--procedure", "multi-position", "--out", work / "mp-plan.json")
    run("simulate", "--plan", work / "mp-plan.json", "--device", "mpu6050-hand", "--seed", 2, "--out",
        work / "mp.csv")
    log = gyrocal.simulate(str(work / "mp-plan.json"), device="mpu6050-hand", seed=2)
    prog = read_csv(work / "mp.csv")
    for name in log.names:
        assert np.array_equal(log[name], prog[name]), name


def test_segment_gives_the_programs_means(rate_table, work):
    log = gyrocal.read_log(str(rate_table / "log.csv"))
    means = gyrocal.segment(log)
    assert means.method == "true-rate columns" or "true" in means.method
    path = work / "means.csv"
    means.save(str(path))
    strip = lambda p: [line for line in open(p) if not line.startswith("#")]
    assert strip(path) == strip(rate_table / "means.csv")
    from_file = gyrocal.segment(str(rate_table / "log.csv"))
    assert np.array_equal(from_file.table, means.table)
    t = means.table
    assert t.dtype.names[:3] == ("axis", "rate_dps", "n") and len(t) == len(means)
    assert set(t["axis"]) == {b"x", b"y", b"z"}
    assert np.array_equal(gyrocal.read_means(str(rate_table / "means.csv")).table["gx"], t["gx"])


def test_segment_by_plan_timing(rate_table):
    log = gyrocal.read_log(str(rate_table / "log.csv"))
    bare = gyrocal.Log({n: log[n] for n in ("t", "gx", "gy", "gz")})
    with pytest.raises(gyrocal.Error, match="plan"):
        gyrocal.segment(bare)
    means = gyrocal.segment(bare, plan=str(rate_table / "plan.json"))
    assert len(means) == len(gyrocal.segment(log))


@pytest.mark.parametrize("name,settings,flags", MODELS, ids=[m[0] for m in MODELS])
def test_fit_gives_the_programs_model(rate_table, work, name, settings, flags):
    out = work / f"{name}.json"
    run("fit", "--means", rate_table / "means.csv", "--model", name, *flags, "--out", out)
    model = gyrocal.fit(str(rate_table / "means.csv"), name, **settings)
    assert model.to_dict() == read_json(out)
    assert model.type == read_json(out)["type"]
    same = gyrocal.fit(gyrocal.read_means(str(rate_table / "means.csv")), name, **settings)
    assert same.to_dict() == model.to_dict()


def test_fit_refuses_unknown_models_and_settings(rate_table):
    with pytest.raises(gyrocal.Error, match="linear") as e:
        gyrocal.fit(str(rate_table / "means.csv"), "quadratic")
    assert e.value.kind == "usage"
    with pytest.raises(gyrocal.Error, match="degree"):
        gyrocal.fit(str(rate_table / "means.csv"), "poly", colour=3)


def test_fit_procedure_on_the_real_recording(work):
    out = work / "real.json"
    run("fit", "--procedure", "multi-position", "--log", REAL / "multipos_calibration.csv", "--out", out)
    fit = gyrocal.fit_procedure(gyrocal.read_log(str(REAL / "multipos_calibration.csv")), "multi-position")
    assert fit.model.to_dict() == read_json(out)
    assert fit.static_intervals >= 9 and fit.motions_used > 0
    assert "pose" in fit.report.lower()
    doc = fit.model.to_dict()
    se = fit.standard_errors
    assert se["K"] == doc["fit"]["K_sd"] and se["bias_dps"] == doc["fit"]["bias_sd_dps"]
    assert se["accel_K"] == doc["fit"]["accel_K_sd"]
    assert 0 < se["K"][0][0] < 0.05 and 0 < se["bias_dps"][0] < 0.05
    with pytest.raises(gyrocal.Error, match="procedure"):
        gyrocal.fit_procedure(gyrocal.read_log(str(REAL / "multipos_calibration.csv")), "sideways")
    no_accel = gyrocal.Log({n: gyrocal.read_log(str(REAL / "static_test_100s.csv"))[n] for n in ("t", "gx", "gy", "gz")})
    with pytest.raises(gyrocal.Error, match="ax"):
        gyrocal.fit_procedure(no_accel)


def test_model_files_round_trip(rate_table, work):
    m = gyrocal.Model.load(str(rate_table / "linear.json"))
    assert m.source == "linear.json" and m.parameter_count == 12
    m.save(str(work / "copy.json"))
    assert read_json(work / "copy.json") == read_json(rate_table / "linear.json")
    assert gyrocal.Model.from_dict(m.to_dict()).to_dict() == m.to_dict()
    assert "b (deg/s)" in m.summary
    doc = m.to_dict()
    doc["K"] = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
    with pytest.raises(gyrocal.Error, match="K"):
        gyrocal.Model.from_dict(doc)
    with pytest.raises(gyrocal.Error):
        gyrocal.Model.load(str(REAL / "LICENSE"))


def test_compensate_gives_the_programs_rates(rate_table, work):
    run("compensate", "--model", rate_table / "linear.json", "--in", rate_table / "log.csv", "--out",
        work / "comp.csv")
    prog = read_csv(work / "comp.csv")
    log = gyrocal.read_log(str(rate_table / "log.csv"))
    m = gyrocal.Model.load(str(rate_table / "linear.json"))
    w = m.compensate(log.gyro())
    for i, name in enumerate(("gx", "gy", "gz")):
        assert np.max(np.abs(w[:, i] - prog[name])) <= 0.5e-6 + 1e-9, name
    whole = m.compensate(log)
    assert np.array_equal(np.column_stack([whole.gx, whole.gy, whole.gz]), w)
    assert np.array_equal(m.compensate(log.gyro(), threads=1), w)
    out = np.empty_like(w)
    assert m.compensate(log.gyro(), out=out) is not None and np.array_equal(out, w)


def test_compensate_a_thermal_model_with_temperature(thermal, work):
    run("compensate", "--model", thermal / "thermal.json", "--in", thermal / "cycle.csv", "--out",
        work / "tcomp.csv")
    prog = read_csv(work / "tcomp.csv")
    log = gyrocal.read_log(str(thermal / "cycle.csv"))
    m = gyrocal.Model.load(str(thermal / "thermal.json"))
    assert m.thermal and m.to_dict()["thermal"]["lag_s"] > 0
    w = m.compensate(log.gyro(), temp=log.temp, t=log.t)
    for i, name in enumerate(("gx", "gy", "gz")):
        assert np.max(np.abs(w[:, i] - prog[name])) <= 0.5e-6 + 1e-9, name
    with pytest.raises(gyrocal.Error, match="temp"):
        m.compensate(log.gyro())
    with pytest.raises(gyrocal.Error, match="lag"):
        m.compensate(log.gyro(), temp=log.temp)
    hot = log.temp + 100
    with pytest.warns(UserWarning, match="range"):
        m.compensate(log.gyro(), temp=hot, t=log.t)
    bad = log.temp.copy()
    bad[7] = np.nan
    with pytest.raises(gyrocal.Error) as e:
        m.compensate(log.gyro(), temp=bad, t=log.t)
    assert e.value.file == "<array>" and e.value.line == 8


def test_fit_thermal_gives_the_programs_model(thermal, rate_table, work):
    prog = read_json(thermal / "thermal.json")
    m = gyrocal.fit_thermal(str(thermal / "cycle.csv"), hysteresis="lag")
    assert m.to_dict() == prog and m.thermal
    in_memory = gyrocal.fit_thermal(gyrocal.read_log(str(thermal / "cycle.csv")), hysteresis="lag")
    assert in_memory.to_dict()["thermal"] == prog["thermal"]
    run("fit", "--thermal", "--log", thermal / "cycle.csv", "--degree", "auto", "--hysteresis", "off", "--base",
        rate_table / "linear.json", "--out", work / "tb.json")
    tb = gyrocal.fit_thermal(str(thermal / "cycle.csv"), degree="auto", hysteresis="off",
                             base=gyrocal.Model.load(str(rate_table / "linear.json")))
    assert tb.to_dict() == read_json(work / "tb.json")
    with pytest.raises(gyrocal.Error, match="temp"):
        gyrocal.fit_thermal(str(REAL / "static_test_100s.csv"))
    with pytest.raises(gyrocal.Error, match="thermal part already"):
        gyrocal.fit_thermal(str(thermal / "cycle.csv"), base=m)
    with pytest.raises(gyrocal.Error, match="degree"):
        gyrocal.fit_thermal(str(thermal / "cycle.csv"), degree="high")


def test_compensate_refuses_wrong_shapes(rate_table):
    m = gyrocal.Model.load(str(rate_table / "linear.json"))
    raw = np.zeros((10, 3))
    with pytest.raises(gyrocal.Error, match=r"\(n, 3\)"):
        m.compensate(np.zeros((10, 2)))
    with pytest.raises(gyrocal.Error, match=r"\(n, 3\)"):
        m.compensate(np.zeros(30))
    with pytest.raises(gyrocal.Error, match="out"):
        m.compensate(raw, out=np.zeros((9, 3)))
    with pytest.raises(gyrocal.Error, match="share"):
        m.compensate(raw, out=raw)
    with pytest.raises(gyrocal.Error, match="out"):
        m.compensate(raw, out=np.zeros((3, 10)).T)
    with pytest.raises(gyrocal.Error, match="temp"):
        m.compensate(raw, temp=np.zeros(9))
    assert m.compensate(np.zeros((0, 3))).shape == (0, 3)
