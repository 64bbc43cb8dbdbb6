"""gyrocal.read_log, gyrocal.Log and gyrocal.Error: the same numbers as the program reads."""

import numpy as np
import pytest

import gyrocal
from conftest import REAL, SOURCE, read_csv, run

ULOG = SOURCE / "tests" / "data" / "logformats" / "ulog" / "pyulog__sample_log_small.ulg"

def test_real_csv_is_read_as_the_program_converts_it(work):
    log = gyrocal.read_log(str(REAL / "multipos_calibration.csv"))
    run("convert", "--log", REAL / "multipos_calibration.csv", "--out", work / "multipos.csv")
    prog = read_csv(work / "multipos.csv")
    assert log.names == list(prog)
    for name in log.names:
        assert np.array_equal(log[name], prog[name]), name
    assert log.format == "CSV" and log.topic == ""
    assert len(log) == len(prog["t"])
    assert log.rate_hz == pytest.approx(100, rel=1e-6)

def test_ulog_stream_and_units_as_the_program(work):
    log = gyrocal.read_log(str(ULOG))
    run("convert", "--log", ULOG, "--out", work / "ulog.csv")
    prog = read_csv(work / "ulog.csv")
    for name in ("t", "gx", "gy", "gz"):
        assert np.array_equal(log[name], prog[name]), name
    assert log.format == "PX4 ULog"
    assert log.topic != ""
    assert any(log.topic in n for n in log.notices)
    other = gyrocal.read_log(str(ULOG), topic=log.topic, instance=1)
    assert not np.array_equal(other.gx[:100], log.gx[:100])

def test_columns_are_views_of_the_log():
    log = gyrocal.read_log(str(REAL / "static_test_100s.csv"))
    a, b = log.gx, log["gx"]
    assert a.dtype == np.float64 and a.flags.c_contiguous
    assert np.shares_memory(a, b)
    first = float(a[0])
    a[0] = 12345.0
    assert log["gx"][0] == 12345.0
    a[0] = first
    assert "gx" in log and "wx" not in log
    with pytest.raises(AttributeError):
        log.wx
    g = log.gyro()
    assert g.shape == (len(log), 3) and not np.shares_memory(g, a)
    assert np.array_equal(g[:, 2], log.gz)
    assert np.array_equal(log.accel()[:, 0], log.ax)

def test_time_window_and_counts(work):
    log = gyrocal.read_log(str(REAL / "static_test_100s.csv"), start_s=10, end_s=20)
    assert log.t[0] - 0 >= 10 and log.t[-1] <= 20 + 1e-9
    counts = work / "counts.csv"
    counts.write_text("t,gx,gy,gz\n0,131,0,-262\n0.01,262,131,0\n")
    c = gyrocal.read_log(str(counts), lsb_per_dps=131)
    assert list(c.gx) == [1.0, 2.0] and list(c.gz) == [-2.0, 0.0]

def test_log_from_arrays_round_trips_through_a_file(work):
    t = np.arange(5) * 0.01
    log = gyrocal.Log({"t": t, "gx": [1, 2, 3, 4, 5], "gy": np.zeros(5), "gz": np.ones(5, dtype=np.float32)})
    assert log.format == "memory" and log.names == ["t", "gx", "gy", "gz"]
    path = work / "arrays.csv"
    log.save(str(path), comment="five samples")
    again = gyrocal.read_log(str(path))
    for name in log.names:
        assert np.array_equal(again[name], log[name])
    assert "five samples" in path.read_text()

def test_log_from_arrays_refuses_what_is_no_log():
    with pytest.raises(gyrocal.Error, match="gz"):
        gyrocal.Log({"gx": [1.0], "gy": [1.0]})
    with pytest.raises(gyrocal.Error, match="values"):
        gyrocal.Log({"gx": [1.0, 2.0], "gy": [1.0], "gz": [1.0]})
    with pytest.raises(gyrocal.Error, match="one-dimensional"):
        gyrocal.Log({"gx": [[1.0]], "gy": [1.0], "gz": [1.0]})

def test_error_names_the_file_and_line(work):
    bad = work / "bad.csv"
    bad.write_text("t,gx,gy,gz\n0,1,2,3\n0.01,1,x,3\n")
    with pytest.raises(gyrocal.Error) as e:
        gyrocal.read_log(str(bad))
    assert isinstance(e.value, ValueError)
    assert e.value.file == str(bad) and e.value.line == 3 and e.value.kind == "data"
    r = run_fail("convert", "--log", bad, "--out", work / "never.csv")
    assert str(e.value) in r

def test_missing_file_and_bad_settings_raise():
    with pytest.raises(gyrocal.Error, match="no-such-file"):
        gyrocal.read_log("/no-such-file.csv")
    with pytest.raises(gyrocal.Error) as e:
        gyrocal.read_log(str(REAL / "static_test_100s.csv"), lsb_per_dps=-1)
    assert e.value.kind == "usage"
    with pytest.raises(gyrocal.Error) as e:
        gyrocal.read_log(str(ULOG), topic="no_such_topic")
    assert e.value.file == str(ULOG)

def run_fail(*args):
    import subprocess

    from conftest import program

    r = subprocess.run([program(), *map(str, args)], capture_output=True, text=True)
    assert r.returncode != 0
    return r.stderr
