"""Synthetic reproductions of paper 004 Tables 7 (fixed attitude) and 8 (attitude compensation)."""

from uadlib.landing.pixel_tables import attitude_compensation_table, attitude_sweep, fixed_attitude_table


def test_table7_structure_and_accuracy():
    rows = fixed_attitude_table(pixel_noise_px=0.0, range_noise_m=0.0)
    assert [r["parameter"] for r in rows] == ["X distance (m)", "Y distance (m)"]
    assert rows[0]["true_value"] == "[-0.4, 0.4]" and rows[1]["true_value"] == "0.0"
    assert max(r["max_error_m"] for r in rows) < 1e-3  # noise-free: only the thin-lens depth term
    noisy = fixed_attitude_table(pixel_noise_px=1.0, range_noise_m=0.01, frames=100)
    # One pixel at 2.54 m is ~6.7 mm; the maximum of 500 draws stays within a few sigma.
    assert 0.005 < max(r["max_error_m"] for r in noisy) < 0.04


def test_table8_compensation_reduces_every_error():
    roll, pitch = attitude_sweep(duration_s=10.0, max_roll_deg=12, max_pitch_deg=12)
    rows = attitude_compensation_table(roll=roll, pitch=pitch)
    assert [r["parameter"].split()[1] for r in rows] == ["height", "X", "Y"]
    assert [r["true_value"] for r in rows] == [2.54, -0.8, 1.22]
    for row in rows:
        assert row["frames"] > 0
        assert row["max_error_with_m"] < 0.25 * row["max_error_without_m"]
        assert row["reduction_pct"] > 75
        assert row["with"][0] <= row["true_value"] + 0.05 and row["with"][1] >= row["true_value"] - 0.05
    exact = attitude_compensation_table(roll=roll, pitch=pitch, pixel_noise_px=0, range_noise_m=0, attitude_noise_deg=0)
    assert all(r["max_error_with_m"] < 2e-3 for r in exact)
    # The per-axis Eq. 14 is better than nothing but worse than the exact ray intersection.
    for r in exact[1:]:
        assert r["max_error_with_m"] < r["max_error_eq14_m"] < r["max_error_without_m"]
