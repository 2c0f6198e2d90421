"""The run folder answers what it holds (cellshrink/io/run_folder.py): its config, its states,
the state of a nominal and a state's files, with one-line errors."""

from __future__ import annotations

import pytest

from cellshrink.io.run_folder import (FINAL_VTU, HISTORY_CSV, RunFolder, RunFolderError, StateFolder, same_nominal,
                                      snap_step, state_folder_name)


def _folder(tmp_path, text='food = "carrot"\n[sweep]\nstates = [1.0, 0.5, 0.2]\n[steady]\nv_rms_tol_m_s = 0.01\n'):
    (tmp_path / "config.resolved.toml").write_text(text)
    return RunFolder(tmp_path)


def test_config_and_states(tmp_path):
    folder = _folder(tmp_path)
    assert folder.is_run_folder() and folder.config()["food"] == "carrot"
    assert folder.config_text().startswith('food = "carrot"')
    assert folder.nominals() == [1.0, 0.5, 0.2]
    states = folder.states()
    assert [(s.index, s.nominal, s.folder.name, s.label) for s in states] == [
        (0, 1.0, "00_x1.00", "X/X0 = 1.00"), (1, 0.5, "01_x0.50", "X/X0 = 0.50"), (2, 0.2, "02_x0.20", "X/X0 = 0.20")]
    assert folder.state_for(0.5 + 1e-12) == states[1] and same_nominal(0.2, 0.2 + 1e-10)
    with pytest.raises(RunFolderError, match=r"^0.3 is not in the sweep; allowed: 1, 0.5, 0.2$"):
        folder.state_for(0.3)


def test_dumps_of_a_state(tmp_path):
    state = _folder(tmp_path).state(1, 0.5)
    assert state == StateFolder(tmp_path / "states" / state_folder_name(1, 0.5)) and state.label == "X/X0 = 0.50"
    assert state.final_vtu.name == "final.vtu" and state.final_vtp.name == "final.vtp"
    assert [p.name for p in state.dumps("failure")] == ["failure.vtu", "failure.vtp"]
    assert state.pvd("vtp").name == "particles_vtp.pvd" and state.result.name == "result.json"
    assert state.history.name == HISTORY_CSV and state.checkpoint.name == "checkpoint.npz"
    state.path.mkdir(parents=True)
    for name in ("snap_00000500.vtu", "snap_00000500.vtp", "final.vtu"):
        (state.path / name).write_text("")
    assert [p.name for p in state.snapshots()] == ["snap_00000500.vtp", "snap_00000500.vtu"]
    assert snap_step("snap_00000500.vtu") == 500 and snap_step("final.vtu") is None
    assert state.has(FINAL_VTU) and not state.has(HISTORY_CSV)


def test_select(tmp_path):
    folder = _folder(tmp_path)
    for index, nominal in ((0, 1.0), (2, 0.2)):
        folder.state(index, nominal).path.mkdir(parents=True)
        folder.state(index, nominal).final_vtu.write_text("")
    assert [s.nominal for s in folder.select(None, FINAL_VTU)] == [1.0, 0.2]
    assert [s.nominal for s in folder.select(None, FINAL_VTU, defaults=(0.2, 0.1))] == [0.2]
    assert [s.nominal for s in folder.select([0.2, 1.0, 0.2], FINAL_VTU)] == [0.2, 1.0]
    with pytest.raises(RunFolderError, match="0.5: .*01_x0.50 has no final.vtu"):
        folder.select([0.5], FINAL_VTU)
    with pytest.raises(RunFolderError, match="no state has a history.csv yet"):
        folder.select(None, HISTORY_CSV)


def test_errors_name_the_file(tmp_path):
    with pytest.raises(RunFolderError, match="no config.resolved.toml; is this a cellshrink run folder"):
        RunFolder(tmp_path).config()
    folder = _folder(tmp_path, "[sweep\n")
    with pytest.raises(RunFolderError, match=r"config.resolved.toml: unreadable \("):
        folder.config()
    folder = _folder(tmp_path, 'food = "apple"\n')
    with pytest.raises(RunFolderError, match="no sweep.states"):
        folder.states()
