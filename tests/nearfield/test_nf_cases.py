"""Near field stand-alone cases: settings, results.h5 layout, dam break vs Martin & Moyce."""
import h5py
import numpy as np
import pytest

from wavecouple.services.nearfield.cases import A_MM, CASES, case_settings, run_case

# Martin, J.C. & Moyce, W.J. (1952) "Part IV. An experimental study of the
# collapse of liquid columns on a rigid horizontal plane", Phil. Trans. R. Soc.
# Lond. A 244, 312-324, Fig. 3: column width a = 2.25 in, height 2a (n^2 = 2);
# (T = t sqrt(2 g / a), Z = x / a), as digitised in PySPH's db_exp_data.py
# (points with Z <= 7, i.e. before the front reaches our tank's wall at Z = 8).
MARTIN_MOYCE_N2_A225 = np.array([
    [0.832, 1.217], [1.219, 1.474], [1.997, 2.292], [2.547, 2.995],
    [3.345, 4.134], [4.034, 4.944], [4.418, 5.881], [5.091, 6.980],
])


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/nearfield/conftest.py


def test_bad_setting_names_key_value_and_valid_keys():
    with pytest.raises(ValueError) as e:
        case_settings("dam-break", {"colum_width": 0.1})
    msg = str(e.value)
    assert "colum_width" in msg and "0.1" in msg and "column_width" in msg and "tank_length" in msg
    with pytest.raises(ValueError, match="valid cases"):
        case_settings("tsunami", {})
    with pytest.raises(ValueError, match="not a number"):
        case_settings("dam-break", {"dp": "fine"})


def test_still_water_case_writes_results(tmp_path):
    p = run_case("still-water", {"duration": 0.1, "dp": 0.03}, tmp_path)
    with h5py.File(p) as f:
        assert f.attrs["status"] == "complete"
        assert '"case": "still-water"' in f.attrs["scene"]
        assert f.attrs["wall_time_s"] > 0 and f.attrs["version"]
        assert f["case/time"].attrs["units"] == "s"
        assert f["case/eta"].shape == (f["case/time"].shape[0], 5)
        assert np.abs(f["case/eta"][:]).max() < 0.2 * 0.03


@pytest.mark.slow
def test_dam_break_front_vs_martin_moyce(tmp_path):
    """dp = a/25 (2.29 mm; 1250 fluid particles), alpha = 0.1 (DualSPHysics' value for
    violent flows), c0 = 20 sqrt(g 2a).  Measured here: front ahead of the measurements
    by a mean |error| of 4.6 % (7.3 % at dp = a/40); PySPH's own example lands 12-15 %
    ahead.  Asserted: mean |error| < 8 % over the 8 measured points (Z <= 7)."""
    dp = A_MM / 25
    p = run_case("dam-break", {"dp": dp, "duration": 0.28}, tmp_path)
    with h5py.File(p) as f:
        assert f.attrs["status"] == "complete"
        T = f["case/time_star"][:]
        Z = f["case/front_star"][:]
        assert f["case/front"].attrs["units"] == "m"
        assert f["case/front"].shape == f["case/time"].shape
    zs = np.interp(MARTIN_MOYCE_N2_A225[:, 0], T, Z)
    err = (zs - MARTIN_MOYCE_N2_A225[:, 1]) / MARTIN_MOYCE_N2_A225[:, 1]
    assert np.abs(err).mean() < 0.08, err


def test_piston_case_passes_visco_bound_factor(tmp_path, monkeypatch):
    """``--set visco_bound_factor=0`` (free-slip walls, for comparing with inviscid wavemaker theory) reaches
    the solver; a negative value is refused with the solver's message naming it, and the failure is recorded."""
    import wavecouple.services.nearfield.cases as C

    seen, real = {}, C.NearField

    def spy(**kw):
        seen.update(kw)
        return real(**kw)

    monkeypatch.setattr(C, "NearField", spy)
    small = dict(depth=0.1, height=0.02, dp=0.01, wavelengths=1.0, damping_wavelengths=0.5, periods=0.02,
                 gauge_wavelengths=[0.5])
    run_case("piston", dict(small, visco_bound_factor="0"), tmp_path / "ok")
    assert seen["visco_bound_factor"] == 0.0
    with pytest.raises(ValueError, match="visco_bound_factor = -1"):
        run_case("piston", dict(small, visco_bound_factor=-1), tmp_path / "bad")
    with h5py.File(tmp_path / "bad" / "results.h5") as f:
        assert f.attrs["status"].startswith("failed: ValueError")


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_case_passes_the_boundary_method(tmp_path, monkeypatch, case):
    """``--set boundary=...`` reaches the solver of every case (the solver is stopped as soon as it is
    built: this checks the wiring, test_nf_mdbc.py the method); the default is DualSPHysics' DBC but for
    the piston (mDBC, test_nf_piston.py)."""
    import wavecouple.services.nearfield.cases as C

    assert CASES[case]["boundary"] == ("mdbc" if case == "piston" else "dbc")
    seen = {}

    class Built(Exception):
        pass

    def spy(**kw):
        seen.update(kw)
        raise Built

    monkeypatch.setattr(C, "NearField", spy)
    with pytest.raises(Built):
        run_case(case, dict(boundary="mdbc" if case != "piston" else "dbc"), tmp_path)
    assert seen["boundary"] == ("mdbc" if case != "piston" else "dbc")
