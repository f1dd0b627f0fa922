"""Claim verdicts follow the thresholds in code, from a synthetic summary table."""

import pandas as pd

from mpfluids.report.build import CONFIRMED, NOT, PARTLY, THRESHOLDS, evaluate_claims, fmt

METHODS = ["symmetric", "anisotropic", "multiphase"]


def summary(**over):
    base = {("s", "symmetric", "gap_thickness_d"): 0.2, ("s", "symmetric", "overlap_thickness_d"): 0.1,
            ("s", "anisotropic", "gap_thickness_d"): 0.6, ("s", "anisotropic", "overlap_thickness_d"): 0.0,
            ("s", "multiphase", "gap_thickness_d"): 0.01, ("s", "multiphase", "overlap_thickness_d"): 0.0,
            ("s", "symmetric", "roughness_deg"): 10.0, ("s", "anisotropic", "roughness_deg"): 5.0,
            ("s", "multiphase", "roughness_deg"): 5.0,
            ("density_contrast", "", "modified_max_error"): 0.0, ("density_contrast", "", "standard_max_error"): 0.6,
            ("s", "", "wrong_order_initial"): 0.9, ("s", "", "wrong_order_final"): 0.02,
            ("s", "", "layer_order_final"): 1.0, ("s", "", "particles_lost_max"): 0.0}
    base.update(over)
    return pd.DataFrame([dict(scene=k[0], method=k[1], quantity=k[2], value=v) for k, v in base.items()])


def verdicts(df):
    return {c.number: c.verdict for c in evaluate_claims(df, ["s"], METHODS)}


def test_all_claims_confirmed_on_an_ideal_summary():
    assert verdicts(summary()) == {k: CONFIRMED for k in range(1, 7)}


def test_verdicts_flip_at_the_thresholds():
    t = THRESHOLDS
    df = summary()
    df.loc[(df.method == "symmetric") & (df.quantity == "overlap_thickness_d"), "value"] = t["defect_present"] / 2
    assert verdicts(df)[1] == PARTLY
    df.loc[(df.method == "multiphase") & (df.quantity == "gap_thickness_d"), "value"] = 2 * t["defect_absent"]
    assert verdicts(df)[3] == NOT
    df.loc[(df.method == "anisotropic") & (df.quantity == "roughness_deg"), "value"] = 11.0
    assert verdicts(df)[4] == PARTLY
    df.loc[df.quantity == "standard_max_error", "value"] = 0.01
    assert verdicts(df)[5] == PARTLY
    df.loc[df.quantity == "particles_lost_max", "value"] = 3
    assert verdicts(df)[6] == PARTLY      # closer to layered than at the start, but particles leak
    df.loc[df.quantity == "wrong_order_final", "value"] = 0.95
    assert verdicts(df)[6] == NOT


def test_measured_text_quotes_the_formatted_values():
    claims = evaluate_claims(summary(), ["s"], METHODS)
    assert fmt(0.6) in claims[1].measured and fmt(0.01) in claims[2].measured


def test_scenes_without_an_interface_do_not_count():
    nan = float("nan")
    df = pd.concat([summary(), pd.DataFrame([dict(scene="t", method=m, quantity=q, value=nan)
                                             for m in METHODS for q in ("gap_thickness_d", "overlap_thickness_d")])])
    claims = evaluate_claims(df, ["s", "t"], METHODS)
    assert [c.verdict for c in claims[:3]] == [CONFIRMED] * 3
    assert "n/a" in claims[0].measured
    only_t = evaluate_claims(df, ["t"], METHODS)
    assert [c.verdict for c in only_t[:3]] == [NOT] * 3
