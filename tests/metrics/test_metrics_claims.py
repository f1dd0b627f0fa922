"""Claim verdicts follow the thresholds in code, from a synthetic summary table."""

import pandas as pd

from mpfluids.report.build import CONFIRMED, NOT, PARTLY, THRESHOLDS, evaluate_claims, fmt

METHODS = ["symmetric", "anisotropic", "multiphase", "partition"]


def summary(**over):
    base = {("s", "symmetric", "gap_thickness_d"): 0.2, ("s", "symmetric", "overlap_thickness_d"): 0.1,
            ("s", "anisotropic", "gap_thickness_d"): 0.6, ("s", "anisotropic", "overlap_thickness_d"): 0.0,
            ("s", "multiphase", "gap_thickness_d"): 0.01, ("s", "multiphase", "overlap_thickness_d"): 0.0,
            ("s", "symmetric", "normal_noise_deg"): 10.0, ("s", "anisotropic", "normal_noise_deg"): 5.0,
            ("s", "multiphase", "normal_noise_deg"): 5.0,
            ("s", "partition", "gap_thickness_d"): 0.001, ("s", "partition", "overlap_thickness_d"): 0.0,
            ("s", "partition", "free_surface_median_d"): 0.02, ("s", "partition", "volume_error_max_abs"): 0.01,
            ("s", "partition", "self_intersecting_faces_max"): 0.0,
            ("s", "partition", "normal_noise_bulk_deg"): 4.0, ("s", "symmetric", "normal_noise_bulk_deg"): 9.0,
            ("s", "anisotropic", "normal_noise_bulk_deg"): 4.5, ("s", "multiphase", "normal_noise_bulk_deg"): 4.8,
            ("density_contrast", "", "modified_max_error"): 0.0, ("density_contrast", "", "standard_max_error"): 0.6,
            ("s", "", "wrong_order_initial"): 0.9, ("s", "", "wrong_order_final"): 0.02,
            ("s", "", "layer_order_final"): 1.0, ("s", "", "particles_lost_max"): 0.0}
    for sc in ("iso_sweep_lattice", "iso_sweep_frame"):  # no iso closes the baselines' interfaces
        base.update({(sc, "symmetric", "sweep_min_defect_d"): 0.07, (sc, "symmetric", "sweep_best_iso"): 0.54,
                     (sc, "symmetric", "sweep_best_gap_d"): 0.06, (sc, "symmetric", "sweep_best_overlap_d"): 0.01,
                     (sc, "anisotropic", "sweep_min_defect_d"): 0.9, (sc, "anisotropic", "sweep_best_iso"): 0.01,
                     (sc, "anisotropic", "sweep_best_gap_d"): 0.9, (sc, "anisotropic", "sweep_best_overlap_d"): 0.0})
    base.update(over)
    return pd.DataFrame([dict(scene=k[0], method=k[1], quantity=k[2], value=v) for k, v in base.items()])


def verdicts(df):
    return {c.number: c.verdict for c in evaluate_claims(df, ["s"], METHODS)}


def test_all_claims_confirmed_on_an_ideal_summary():
    assert verdicts(summary()) == {k: CONFIRMED for k in range(1, 8)}


def test_partition_must_be_valid_and_as_smooth_as_the_smoothest_other_method():
    def with_partition(quantity, value):
        df = summary()
        df.loc[(df.method == "partition") & (df.quantity == quantity), "value"] = value
        return verdicts(df)[7]

    assert with_partition("self_intersecting_faces_max", 1.0) == NOT
    assert with_partition("normal_noise_bulk_deg", 4.6) == NOT  # above anisotropic's 4.5
    assert with_partition("normal_noise_bulk_deg", 4.5) == CONFIRMED  # a tie is enough


def test_partition_droplets_must_be_as_round_as_symmetric_ones():
    def with_sphericity(partition, symmetric):
        df = summary()
        rows = [dict(scene="s", method=m, quantity="droplet_sphericity", value=v)
                for m, v in (("partition", partition), ("symmetric", symmetric))]
        return verdicts(pd.concat([df, pd.DataFrame(rows)], ignore_index=True))[7]

    assert with_sphericity(0.8, 0.7) == CONFIRMED
    assert with_sphericity(0.6, 0.7) == NOT
    assert with_sphericity(float("nan"), 0.7) == CONFIRMED  # no droplets: nothing to compare


def test_verdicts_flip_at_the_thresholds():
    t = THRESHOLDS
    df = summary()
    # claims 1 and 2 follow the sweep minima, not the values at the default iso
    df.loc[(df.method == "symmetric") & (df.quantity == "overlap_thickness_d"), "value"] = t["defect_present"] / 2
    assert verdicts(df)[1] == CONFIRMED
    lattice = df.scene == "iso_sweep_lattice"
    df.loc[lattice & (df.method == "symmetric") & (df.quantity == "sweep_min_defect_d"), "value"] = 0.04
    assert verdicts(df)[1] == PARTLY
    df.loc[(df.method == "symmetric") & (df.quantity == "sweep_min_defect_d"), "value"] = 0.04
    assert verdicts(df)[1] == NOT
    # an anisotropic minimum that is an overlap is not a void
    df.loc[lattice & (df.method == "anisotropic") & (df.quantity == "sweep_best_overlap_d"), "value"] = 1.0
    assert verdicts(df)[2] == PARTLY
    df.loc[(df.method == "multiphase") & (df.quantity == "gap_thickness_d"), "value"] = 2 * t["defect_absent"]
    assert verdicts(df)[3] == NOT
    df.loc[(df.method == "anisotropic") & (df.quantity == "normal_noise_deg"), "value"] = 11.0
    assert verdicts(df)[4] == PARTLY
    df.loc[(df.method == "partition") & (df.quantity == "volume_error_max_abs"), "value"] = 2 * t["volume"]
    assert verdicts(df)[7] == NOT
    df.loc[df.quantity == "standard_max_error", "value"] = 0.01
    assert verdicts(df)[5] == PARTLY
    df.loc[df.quantity == "particles_lost_max", "value"] = 3
    assert verdicts(df)[6] == PARTLY      # closer to layered than at the start, but particles leak
    df.loc[df.quantity == "wrong_order_final", "value"] = 0.95
    assert verdicts(df)[6] == NOT


def test_measured_text_quotes_the_formatted_values():
    claims = evaluate_claims(summary(), ["s"], METHODS)
    assert fmt(0.6) in claims[1].measured and fmt(0.01) in claims[2].measured
    assert fmt(0.07) in claims[0].measured and fmt(0.54) in claims[0].measured


def test_scenes_without_an_interface_do_not_count():
    nan = float("nan")
    df = pd.concat([summary(), pd.DataFrame([dict(scene="t", method=m, quantity=q, value=nan)
                                             for m in METHODS for q in ("gap_thickness_d", "overlap_thickness_d")])])
    claims = evaluate_claims(df, ["s", "t"], METHODS)
    assert [c.verdict for c in claims[:3]] == [CONFIRMED] * 3
    assert "n/a" in claims[0].measured
    only_t = evaluate_claims(df, ["t"], METHODS)
    # claims 1 and 2 rest on the sweep, which does not depend on the scenes
    assert [c.verdict for c in only_t[:3]] == [CONFIRMED, CONFIRMED, NOT]
