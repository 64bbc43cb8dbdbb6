"""No save() writes over a file the object was made from, as the program refuses an output that is
one of its inputs: through another spelling of the path and a symbolic link too, and through every
step that carries the files on (segment, fit, compensate). The file is left as it was."""
import os
import shutil

import numpy as np
import pytest

import gyrocal

from conftest import REAL


@pytest.fixture
def files(rate_table, tmp_path):
    for name in ("log.csv", "plan.json", "means.csv", "linear.json"):
        shutil.copy(rate_table / name, tmp_path / name)
    return tmp_path


def refused(save, path):
    before = open(path, "rb").read()
    with pytest.raises(gyrocal.Error, match="inputs are never overwritten") as e:
        save(str(path))
    assert e.value.kind == "usage"
    assert open(path, "rb").read() == before


def test_a_log_is_not_saved_over_its_file(files):
    log = gyrocal.read_log(str(files / "log.csv"))
    refused(log.save, files / "log.csv")
    refused(log.save, files / "." / "log.csv")
    os.symlink(files / "log.csv", files / "link.csv")
    refused(log.save, files / "link.csv")
    log.save(str(files / "copy.csv"))  # any other file is written
    assert np.array_equal(gyrocal.read_log(str(files / "copy.csv")).gx, log.gx)


def test_the_path_is_held_as_it_was_when_read(files, monkeypatch):
    monkeypatch.chdir(files)
    log = gyrocal.read_log("log.csv")
    monkeypatch.chdir(files.parent)
    refused(log.save, files / "log.csv")


def test_means_models_and_compensated_logs_keep_their_inputs(files):
    log = gyrocal.read_log(str(files / "log.csv"))
    means = gyrocal.segment(log)
    refused(means.save, files / "log.csv")
    from_file = gyrocal.segment(str(files / "log.csv"), plan=str(files / "plan.json"))
    refused(from_file.save, files / "plan.json")
    refused(gyrocal.read_means(str(files / "means.csv")).save, files / "means.csv")
    fitted = gyrocal.fit(str(files / "means.csv"), "linear")
    refused(fitted.save, files / "means.csv")
    refused(gyrocal.fit(means, "linear").save, files / "log.csv")
    loaded = gyrocal.Model.load(str(files / "linear.json"))
    refused(loaded.save, files / "linear.json")
    compensated = loaded.compensate(log)
    refused(compensated.save, files / "log.csv")
    refused(compensated.save, files / "linear.json")
    # a model made from a dict, or a log from arrays, has no file to keep
    free = gyrocal.Model.from_dict(loaded.to_dict())
    free.save(str(files / "linear.json"))
    assert gyrocal.Model.load(str(files / "linear.json")).to_dict() == loaded.to_dict()


def test_a_procedure_fit_and_a_simulation_keep_theirs(files):
    shutil.copy(REAL / "multipos_calibration.csv", files / "multipos.csv")
    with pytest.warns(UserWarning, match="saturates"):  # the session's own warnings, as the program's
        fit = gyrocal.fit_procedure(gyrocal.read_log(str(files / "multipos.csv")), "multi-position")
    refused(fit.model.save, files / "multipos.csv")
    sim = gyrocal.simulate(str(files / "plan.json"), seed=1)
    refused(sim.save, files / "plan.json")
