"""`gcs demo`'s summary: every segment's RMS beside a bound a newcomer can judge (the clean plant's), ok or high."""

from __future__ import annotations

import math

from gcs import demo


def test_the_bound_is_the_clean_plants_figure_with_a_margin() -> None:
    assert demo.bound(0.0) == 0.5 and demo.bound(1.0) == 1.5 and demo.bound(4.0) == 6.0
    assert demo.bound(0.0, "joint") == 1.0 and demo.bound(4.0, "joint") == 6.0


def test_the_clean_reference_scores_each_segment_and_is_within_its_own_bound() -> None:
    clean = demo.clean_reference("robust")
    assert [s["what"] for s in clean] == [p[1] for p in demo.PROFILE[:-1]]
    assert all(math.isfinite(s["att_rms_true_deg"]) and math.isfinite(s["joint_rms_true_deg"]) for s in clean)
    # the hover segment is flown exactly on the clean plant; the yaw step costs degrees while the filter follows it
    assert clean[0]["att_rms_true_deg"] < 1e-3 and clean[3]["att_rms_true_deg"] > 1.0
    table = demo.summary_table([dict(s, att_rms_deg=s["att_rms_true_deg"], joint_rms_deg=s["joint_rms_true_deg"])
                                for s in clean], clean)
    assert f"{len(clean)} of {len(clean)} segments within it" in table


def test_a_segment_beyond_its_bound_reads_high() -> None:
    ref = [{"att_rms_true_deg": 2.0, "joint_rms_true_deg": 1.0}]
    flown = [{"from_s": 11.0, "to_s": 15.0, "what": "yaw 30 deg, level", "att_rms_true_deg": 10.38,
              "att_rms_deg": 10.0, "joint_rms_true_deg": 1.2, "joint_rms_deg": 1.2}]
    line = demo.summary_table(flown, ref).splitlines()[3]
    assert "10.38 /  3.00 high" in line and "1.20 /  2.00 ok" in line
    assert "0 of 1 segments within it" in demo.summary_table(flown, ref)
    # without a reference the figures stand alone, no verdict
    assert "ok" not in demo.summary_table(flown, None) and "high" not in demo.summary_table(flown, None)
