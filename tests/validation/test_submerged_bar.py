"""Case BAR: the far field over a submerged bar against the laboratory (wavecouple.services.validation.submerged_bar)."""
import numpy as np
import pytest

from wavecouple.services.validation import submerged_bar as bar


def test_measured_sources_agree_and_hold_the_incident_wave():
    """The three measured sources (the Delft records Froude-scaled, two digitisations of Beji & Battjes'
    records) agree at their common gauges within 1 mm per harmonic (their spread is the scatter the
    comparison's tolerance is built on), and the Delft records carry the nominal incident wave: first
    harmonic 1.0–1.1 cm (H = 2 cm) with a bound second harmonic of about 0.5 mm before the bar."""
    m = bar.measured_harmonics()
    for x in (10.5, 13.5, 15.7, 19.0):
        src = np.array(list(m[x].values()))
        assert len(src) == 3
        assert np.all(src.max(axis=0) - src.min(axis=0) < 1.0e-3), (x, src)
    a1, a2, _ = m[2.0]["Delft records"]
    assert 0.0100 < a1 < 0.0110 and 0.0003 < a2 < 0.0007
    # over the crest the second and third harmonics grow to the first's order: the case's physics
    a = np.mean(list(m[15.7].values()), axis=0)
    assert a[1] > a[0] and a[2] > 0.5 * a[0]


def test_model_harmonics_recover_a_known_record():
    t = np.arange(0, 40, 0.025)
    x = [10.5, 13.5]
    eta = np.column_stack([0.01 * np.cos(2 * np.pi / bar.PERIOD * t) + 0.004 * np.cos(4 * np.pi / bar.PERIOD * t + 1),
                           0.006 * np.sin(6 * np.pi / bar.PERIOD * t)])
    h = bar.model_harmonics(t, eta, x)
    assert np.allclose(h[10.5], [0.01, 0.004, 0.0], atol=1e-9) and np.allclose(h[13.5], [0, 0, 0.006], atol=1e-9)


@pytest.mark.slow
def test_far_field_over_the_bar_against_the_laboratory(tmp_path):
    """The shipped scene at its own (quick) resolution, run as `wavecouple validate --cases BAR` runs it:
    the nonlinear path (the old H·k rule took the linear one), and at every gauge on and just behind the
    bar (x ≤ 17.3 m) each of the first three harmonics within TOLERANCE_M of the measured mean."""
    res = bar.run_case("quick", tmp_path, log=lambda *a: None)
    assert res["status"] == "complete" and res["farfield_path"] == "nonlinear"
    held = [r for r in res["rows"] if r["holds"]]
    assert [r["x"] for r in held] == [10.5, 12.5, 13.5, 14.5, 15.7, 17.3]
    for r in held:
        err = np.abs(np.array(r["model"]) - np.array(r["measured"]))
        print(f"x {r['x']:5.1f}: model {np.round(1e3 * np.array(r['model']), 2)} measured "
              f"{np.round(1e3 * np.array(r['measured']), 2)} mm")
        assert np.all(err <= bar.TOLERANCE_M), (r["x"], err)
    assert res["ok"]
    md = "\n".join(bar.render(res))
    assert "| 13.5 |" in md and "Beji & Battjes" in md
