"""Model.export_c, export_px4, export_ardupilot: the program's files, and a header that compiles."""
import shutil
import subprocess

import numpy as np
import pytest

import gyrocal
from conftest import REAL, read_csv, run

FORMS = [("f32", {}, []), ("f64", {}, []), ("q31", {"lsb_per_dps": 131.0}, ["--lsb-per-dps", 131])]


@pytest.mark.parametrize("numeric,options,flags", FORMS, ids=[f[0] for f in FORMS])
def test_export_c_is_the_programs_header(rate_table, work, numeric, options, flags):
    out = work / f"gyro-{numeric}.h"
    run("export", "--model", rate_table / "linear.json", "--numeric", numeric, *flags, "--out", out)
    m = gyrocal.Model.load(str(rate_table / "linear.json"))
    text = m.export_c(numeric=numeric, header_name=out.name, **options)
    assert text == out.read_text()
    assert "gyrocal_compensate" in text and "SHA-256 of the model file" in text
    other = m.export_c(numeric=numeric, prefix="imu0", header_name=out.name, **options)
    assert "imu0_compensate" in other and "gyrocal_compensate" not in other


def test_export_c_refuses_bad_settings(rate_table):
    m = gyrocal.Model.load(str(rate_table / "linear.json"))
    with pytest.raises(gyrocal.Error, match="q31|lsb"):
        m.export_c(numeric="q31")
    with pytest.raises(gyrocal.Error, match="prefix|identifier"):
        m.export_c(prefix="9lives")
    with pytest.raises(gyrocal.Error, match="numeric"):
        m.export_c(numeric="f16")


@pytest.mark.parametrize("stack", ["px4", "ardupilot"])
def test_parameter_files_are_the_programs(work, stack):
    model = work / f"hand-{stack}.json"
    run("fit", "--procedure", "multi-position", "--log", REAL / "multipos_calibration.csv", "--out", model)
    out = work / f"hand.{stack}"
    run("export", "--model", model, "--format", stack, "--device", "bench unit", "--out", out)
    m = gyrocal.Model.load(str(model))
    with pytest.warns(UserWarning, match="cannot hold"):
        text = getattr(m, f"export_{stack}")(device="bench unit")
    assert text == out.read_text()
    with pytest.raises(gyrocal.Error, match="Nothing written"):
        getattr(m, f"export_{stack}")(max_dropped_percent=1e-9)


def test_round_trip_read_fit_compensate_export_compile(rate_table, work):
    """read_log -> segment -> fit -> compensate -> export_c, and the header compiled and run."""
    cc = shutil.which("gcc") or shutil.which("cc")
    assert cc, "a C compiler is needed to compile the exported header"
    log = gyrocal.read_log(str(rate_table / "log.csv"))
    model = gyrocal.fit(gyrocal.segment(log), "linear")
    raw = log.gyro()[::97]
    w = model.compensate(raw)
    header = work / "roundtrip.h"
    header.write_text(model.export_c(numeric="f64", prefix="rt", header_name=header.name))
    main = work / "roundtrip.c"
    main.write_text(
        '#include "roundtrip.h"\n#include <stdio.h>\n'
        "int main(void) {\n"
        "  double raw[3], w[3];\n"
        "  if (rt_self_test() != 0) return 2;\n"
        '  while (scanf("%lf %lf %lf", &raw[0], &raw[1], &raw[2]) == 3) {\n'
        "    (void)rt_compensate(raw, w);\n"
        '    printf("%.17g %.17g %.17g\\n", w[0], w[1], w[2]);\n'
        "  }\n  return 0;\n}\n")
    exe = work / "roundtrip"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", str(exe), str(main),
                    "-lm"], check=True, cwd=work)
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in raw)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True)
    assert r.returncode == 0, "the header's self-test failed"
    c = np.loadtxt(r.stdout.splitlines())
    assert c.shape == w.shape
    assert np.max(np.abs(c - w)) <= 1e-9
