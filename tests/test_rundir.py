"""The run folder: published whole or not at all, never overwriting, unusable parents refused."""

import os

import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.sim.outputs.rundir import STAGING, RunFolder, run_stem

STEM = "20260101T000000Z-paper-s1"


def test_publish_renames_the_staging_folder(tmp_path):
    with RunFolder(tmp_path, STEM) as rf:
        assert rf.path.parent == tmp_path and rf.path.name.startswith(f".tmp-{STEM}-")
        assert rf.path in STAGING
        (rf.path / "result.json").write_text("{}")
        folder = rf.publish()
    assert folder == tmp_path / STEM and (folder / "result.json").read_text() == "{}"
    assert [p.name for p in tmp_path.iterdir()] == [STEM]
    assert rf.path not in STAGING


def test_a_second_run_never_overwrites_the_first(tmp_path):
    first = tmp_path / STEM
    first.mkdir()
    (first / "result.json").write_text("{}")
    with RunFolder(tmp_path, STEM) as rf:
        (rf.path / "result.json").write_text('{"new": 1}')
        final = rf.publish()
    assert final.name == f"{STEM}-1"
    assert (first / "result.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == [STEM, f"{STEM}-1"]


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_leaving_without_publishing_removes_everything(tmp_path, exc):
    with pytest.raises(type(exc)):
        with RunFolder(tmp_path, STEM) as rf:
            (rf.path / "result.json").write_text("{}")
            raise exc
    assert list(tmp_path.iterdir()) == []
    assert rf.path not in STAGING


def test_an_unusable_parent_is_bad_input_named_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(InputError) as e:
        with RunFolder(blocker / "runs", STEM):
            pass
    assert e.value.field == "out" and "cannot create" in e.value.reason


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_a_read_only_parent_is_bad_input_named_out(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(InputError, match="is not writable") as e:
        with RunFolder(ro, STEM):
            pass
    assert e.value.field == "out"


def test_run_stem_names_the_run():
    stem = run_stem("my cell/v2", 7, "pareto")
    assert stem.endswith("-my-cell-v2-pareto-s7") and stem[8] == "T" and stem[15] == "Z"
