"""Tables and claims -> the report's markdown and its claims table.

Every number in the report comes from the metrics tables (``summary.csv`` and the tidy
tables of :mod:`mpfluids.metrics.summary`), the scenes, or the code's constants
(calibrated iso values, thresholds). The paper's own values (Tables 1 and 2) are the
constants in :data:`mpfluids.render.paper.PAPER_SCENES`. Each claim's verdict is decided
by :func:`evaluate_claims` with the thresholds in :data:`THRESHOLDS`. Pure: tables in,
text out; :func:`mpfluids.pipeline.report.build_report` reads and writes the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import yaml

from ..metrics.health import ABOVE_SURFACE_D, LAYERED_WRONG_ORDER, SPRAY_NEIGHBOURS
from ..metrics.params import MeasureParams
from ..metrics.smoothness import BULK_PIECE_VOLUME, WALL_BAND
from ..metrics.iso_sweep import ISO_RULE
from ..metrics.summary import SUMMARY_QUANTITIES, SWEEP_SCENES
from ..render.paper import PAPER_SCENES
from ..surface import calibration

__all__ = ["THRESHOLDS", "STAGE_ORDER", "Claim", "evaluate_claims", "claims_table", "fmt", "render_line", "report_markdown"]

#: Verdict thresholds (thicknesses in particle diameters d).
THRESHOLDS = dict(
    defect_present=0.05,   # a gap/overlap thicker than 0.05 d counts as present
    defect_absent=0.05,    # ... and thinner than 0.05 d as absent
    smoother_ratio=0.9,    # normal noise at most 0.9 x the symmetric one counts as smoother
    free_surface=0.1,      # partition: median free-surface displacement within 0.1 d of the reference
    volume=0.05,           # partition: every phase's volume within 5 %
    density_sharp=0.02,    # modified density within 2 % of rho0 next to the interface: jump kept
    density_smeared=0.10,  # standard density off by more than 10 %: smeared
    layered=LAYERED_WRONG_ORDER,  # heavier-above-lighter pair fraction below this in the last frame: layered
    spray=0.05,            # target (paper profile): spray fraction below 5 % from the first impact on
    # At rest in layers (issue 24), every scene's last frame: kinetic energy at most 1 % of its largest,
    # wrong-order fraction at most 0.05, every interface of the layering at most 1.5x a flat one across the
    # container (an emulsion has many times that), no particle more than ABOVE_SURFACE_D d above the fill level.
    rest_kinetic=0.01,
    rest_wrong_order=0.05,
    rest_interface=1.5,
    rest_above_surface=0,
)

CONFIRMED, PARTLY, NOT = "confirmed", "partly", "not confirmed"


def fmt(x) -> str:
    """The one number format of the report: 3 significant digits, "n/a" for None and non-finite.

    Parameters
    ----------
    x : float, int or None

    Returns
    -------
    str
    """
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    x = float(x)
    if x == 0:
        return "0"
    r = float(f"{x:.3g}")
    return f"{r:.0f}" if 1e3 <= abs(r) < 1e7 and r == int(r) else f"{r:g}"


@dataclass
class Claim:
    """One of the paper's claims: what we measured, the verdict and the rule that gave it."""

    number: int
    text: str
    measured: str
    verdict: str
    rule: str
    keys: list = field(default_factory=list)  # (scene, method, quantity) rows of summary.csv quoted


def _lookup(summary):
    return {(r.scene, "" if not isinstance(r.method, str) else r.method, r.quantity): float(r.value)
            for r in summary.itertuples()}


def evaluate_claims(summary, scenes, methods) -> list:
    """The paper's six claims (and claim 7, this project's ``partition``), each measured and judged by :data:`THRESHOLDS`.

    Claims 1 and 2 are judged on the iso sweep (summary scenes
    :data:`mpfluids.metrics.summary.SWEEP_SCENES`), claim 4 on the normal noise.

    Parameters
    ----------
    summary : pandas.DataFrame
        ``summary.csv``: scene, method, quantity, value.
    scenes : sequence of str
        Scene names with two or more phases in the run.
    methods : sequence of str
        Methods in the run.

    Returns
    -------
    list of Claim
    """
    S = _lookup(summary)
    T = THRESHOLDS
    claims = []

    def val(scene, method, q):
        return S.get((scene, method, q), float("nan"))

    def quote(keys):
        parts = []
        for sc in scenes:
            ks = [k for k in keys if k[0] == sc]
            if ks:
                parts.append(f"{sc}: " + ", ".join(f"{_QNAME.get(q, q)}{' ' + m if m and len({k[1] for k in keys}) > 1 else ''}"
                                                   f" {fmt(S.get((sc, m, q)))}" for _, m, q in ks))
        return "; ".join(parts)

    def verdict(flags):
        flags = [bool(f) for f in flags]
        if flags and all(flags):
            return CONFIRMED
        if any(flags):
            return PARTLY
        return NOT

    def has_interface(s, m):
        return np.isfinite(val(s, m, "gap_thickness_d")) and np.isfinite(val(s, m, "overlap_thickness_d"))

    note = " (scenes with a liquid-liquid interface in an extracted frame; n/a: none)"
    sweeps = [sc for sc in SWEEP_SCENES.values() if any(k[0] == sc for k in S)]

    def sweep_quote(method):
        return "; ".join(
            f"{sc.replace('iso_sweep_', '')}: min gap + overlap {fmt(val(sc, method, 'sweep_min_defect_d'))} d "
            f"at iso {fmt(val(sc, method, 'sweep_best_iso'))} (gap {fmt(val(sc, method, 'sweep_best_gap_d'))}, "
            f"overlap {fmt(val(sc, method, 'sweep_best_overlap_d'))})" for sc in sweeps)

    def sweep_keys(method):
        return [(sc, method, q) for sc in sweeps for q in ("sweep_min_defect_d", "sweep_best_iso", "sweep_best_gap_d",
                                                           "sweep_best_overlap_d")]

    sweep_rule = (f"no iso closes the interface: the smallest gap + overlap over the iso sweep > "
                  f"{T['defect_present']} d, on the flat lattice and on the realistic frame")
    # 1 symmetric: overlaps and voids, whatever its iso
    if "symmetric" in methods:
        keys = [(s, "symmetric", q) for s in scenes for q in ("gap_thickness_d", "overlap_thickness_d")]
        flags = [val(sc, "symmetric", "sweep_min_defect_d") > T["defect_present"] for sc in sweeps]
        claims.append(Claim(1, "Symmetric kernels leave overlaps and voids at the interfaces (Fig. 7a)",
                            sweep_quote("symmetric") + "; at the default iso: " + quote(keys), verdict(flags),
                            sweep_rule + " (scene values quoted, not judged)", sweep_keys("symmetric") + keys))
    # 2 anisotropic per phase: voids, whatever its iso
    if "anisotropic" in methods:
        keys = [(s, "anisotropic", "gap_thickness_d") for s in scenes]
        flags = [val(sc, "anisotropic", "sweep_min_defect_d") > T["defect_present"]
                 and val(sc, "anisotropic", "sweep_best_gap_d") > val(sc, "anisotropic", "sweep_best_overlap_d")
                 for sc in sweeps]
        claims.append(Claim(2, "Per-phase anisotropic kernels leave noticeable voids at the interfaces (Figs. 7b, 8a)",
                            sweep_quote("anisotropic") + "; at the default iso: " + quote(keys), verdict(flags),
                            sweep_rule + ", the gap larger than the overlap there (voids); scene values quoted, "
                            "not judged", sweep_keys("anisotropic") + keys))
    # 3 multiphase: neither
    if "multiphase" in methods:
        keys = [(s, "multiphase", q) for s in scenes for q in ("gap_thickness_d", "overlap_thickness_d")]
        flags = [max(val(s, "multiphase", "gap_thickness_d"), val(s, "multiphase", "overlap_thickness_d"))
                 < T["defect_absent"] for s in scenes if has_interface(s, "multiphase")]
        claims.append(Claim(3, "The multiphase method has neither voids nor overlaps (Figs. 7c, 8b)",
                            quote(keys), verdict(flags),
                            f"gap and overlap both < {T['defect_absent']} d in every scene{note}", keys))
    # 4 smoother than symmetric: normal noise at the particle scale
    others = [m for m in ("anisotropic", "multiphase") if m in methods]
    if "symmetric" in methods and others:
        keys = [(s, m, "normal_noise_deg") for s in scenes for m in ["symmetric"] + others]
        flags = [val(s, m, "normal_noise_deg") <= T["smoother_ratio"] * val(s, "symmetric", "normal_noise_deg")
                 for s in scenes for m in others]
        claims.append(Claim(4, "Anisotropic and multiphase surfaces are smoother than symmetric ones",
                            quote(keys), verdict(flags),
                            f"normal noise (RMS angle between vertex normals and their mean over the same sheet within h) <= "
                            f"{T['smoother_ratio']} x symmetric's, every scene and method", keys))
    # 5 density contrast
    keys = [("density_contrast", "", "modified_max_error"), ("density_contrast", "", "standard_max_error")]
    mod, std = val(*keys[0]), val(*keys[1])
    flags = [mod < T["density_sharp"], std > T["density_smeared"]]
    # What the scenes' solver compresses while they run: quoted beside the resting lattice, not judged.
    compressed = [(s, "", q) for s in scenes for q in ("density_error_max_steps", "density_error_max",
                                                       "density_error_p99_max") if (s, "", q) in S]
    claims.append(Claim(5, "The modified density keeps the density jump at an interface; the standard one smears it (Fig. 2)",
                        f"max abs(rho/rho0 - 1) within h of a 1000/200 interface: modified {fmt(mod)}, standard {fmt(std)}"
                        + (f"; compression in the scenes (quoted, not judged; section *Simulation health*): "
                           f"{quote(compressed)}" if compressed else ""),
                        verdict(flags),
                        f"modified < {T['density_sharp']} and standard > {T['density_smeared']} on the resting lattice",
                        keys + compressed))
    # 6 layering
    sim_scenes = sorted({k[0] for k in S if k[2] == "wrong_order_final"})
    keys = [(s, "", q) for s in sim_scenes for q in ("wrong_order_initial", "wrong_order_final", "layer_order_final",
                                                     "particles_lost_max")]
    flags = [val(s, "", "wrong_order_final") < T["layered"] and val(s, "", "layer_order_final") == 1.0
             and val(s, "", "particles_lost_max") == 0 for s in sim_scenes]
    v = verdict(flags)
    if v == NOT and any(val(s, "", "wrong_order_final") < val(s, "", "wrong_order_initial") for s in sim_scenes):
        v = PARTLY  # moving towards layering without reaching it
    def settled(s):
        t = val(s, "", "settle_time")
        if np.isfinite(t):
            keys.append((s, "", "settle_time"))
            return f"settled (below {fmt(T['layered'])} for good) at t = {fmt(t)} s"
        return f"not settled by the end (t = {fmt(val(s, '', 'end_time'))} s)"

    parts = [f"{s}: wrong-order pairs {fmt(val(s, '', 'wrong_order_initial'))} -> {fmt(val(s, '', 'wrong_order_final'))}, "
             f"{settled(s)}, layered by density {'yes' if val(s, '', 'layer_order_final') == 1.0 else 'no'}, "
             f"particles lost {fmt(val(s, '', 'particles_lost_max'))}" for s in sim_scenes]
    keys += [(s, "", "end_time") for s in sim_scenes if not np.isfinite(val(s, "", "settle_time"))]
    claims.append(Claim(6, "Lighter phases float and the fluids settle in layers by density (Figs. 7 to 9)",
                        "; ".join(parts), v,
                        f"last-frame wrong-order fraction < {T['layered']}, mean heights ordered by density and "
                        "no particle lost, every scene (partly: closer to layered than at the start)", keys))
    # 7 this project's method: exact, valid and as smooth as the smoothest of the others
    if "partition" in methods:
        rivals = [m for m in methods if m != "partition"]
        keys = [(s, "partition", q) for s in scenes for q in ("gap_thickness_d", "overlap_thickness_d",
                                                              "free_surface_median_d", "volume_error_max_abs",
                                                              "self_intersecting_faces_max", "normal_noise_bulk_deg")]
        keys += [(s, m, "normal_noise_bulk_deg") for s in scenes for m in rivals]
        keys += [(s, m, "droplet_sphericity") for s in scenes for m in ("partition", "symmetric") if m in methods]

        def smoothest(s):
            return min((val(s, m, "normal_noise_bulk_deg") for m in rivals), default=float("inf"))

        def round_drops(s):
            # Droplets at least as round as symmetric's (no droplets on either side: nothing to compare).
            mine, theirs = val(s, "partition", "droplet_sphericity"), val(s, "symmetric", "droplet_sphericity")
            return not (mine < theirs)

        flags = [val(s, "partition", "gap_thickness_d") + val(s, "partition", "overlap_thickness_d")
                 < T["defect_absent"] and abs(val(s, "partition", "free_surface_median_d")) <= T["free_surface"]
                 and val(s, "partition", "volume_error_max_abs") <= T["volume"]
                 and val(s, "partition", "self_intersecting_faces_max") == 0
                 and val(s, "partition", "normal_noise_bulk_deg") <= smoothest(s) and round_drops(s) for s in scenes
                 if has_interface(s, "partition")]
        claims.append(Claim(7, "(this project, not the paper) `partition`: no gap, no overlap, free surface where "
                            "the particles end, every phase keeps its volume, valid meshes, as smooth as the "
                            "smoothest other method",
                            quote(keys), verdict(flags),
                            f"gap + overlap < {T['defect_absent']} d, abs(free surface) <= {T['free_surface']} d, "
                            f"max abs volume error <= {T['volume']}, no self-intersecting face, bulk normal noise "
                            f"<= the smallest of the other methods' and droplets at least as round as symmetric's, "
                            f"every scene{note}", keys))
    return claims


_QNAME = {"gap_thickness_d": "gap", "overlap_thickness_d": "overlap", "normal_noise_deg": "normal noise [deg]",
          "free_surface_median_d": "free surface [d]", "volume_error_max_abs": "max abs volume error",
          "normal_noise_bulk_deg": "bulk normal noise [deg]",
          "self_intersecting_faces_max": "self-intersecting faces (max)", "droplet_sphericity": "droplet sphericity",
          "density_error_max_steps": "max rho/rho0 - 1 (every step)", "density_error_max": "max rho/rho0 - 1 (frames)",
          "density_error_p99_max": "99th percentile (frames)"}


#: Rules in pipeline order (the runtimes table).
STAGE_ORDER = ["simulate", "extract", "measure_frame", "measure_health", "measure_density_contrast",
                "measure_iso_sweep", "measure_tables", "render_scene", "render_sections", "render_closeups",
                "render_plots"]


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def claims_table(claims) -> pd.DataFrame:
    """The claims as the rows of ``claims.csv``.

    Parameters
    ----------
    claims : sequence of Claim

    Returns
    -------
    pandas.DataFrame
        claim, text, verdict, measured, rule, keys (``scene|method|quantity`` joined by ";").
    """
    return pd.DataFrame([dict(claim=c.number, text=c.text, verdict=c.verdict, measured=c.measured, rule=c.rule,
                              keys=";".join(f"{k[0]}|{k[1]}|{k[2]}" for k in c.keys)) for c in claims])


def _health_over_time(S, health, scenes, config) -> str:
    """The spray and settling part of the health section: per scene, then over time."""
    T = THRESHOLDS
    md = ["### Spray and settling\n",
          f"Spray: particles with fewer than {SPRAY_NEIGHBOURS} fluid neighbours (any phase) closer than h; a particle "
          "inside a lattice has 26 (h = 2 d). Each becomes a blob of its own in a reconstructed surface. The first "
          "impact is the frame of the largest kinetic energy per unit mass (the falling fluid at its fastest). The "
          f"target, set for the paper profile, is a spray fraction below {fmt(100 * T['spray'])} % from the first "
          "impact on. A poured jet counts as spray where its fall has stretched it (its layers farther apart than h), "
          "so for a pour the largest spray fraction after the inflow has ended is given too (\"after the pour only\": "
          "the target is met once the jet is gone). Settled: the first time from which the wrong-order fraction "
          f"stays below {fmt(T['layered'])} to the last frame.\n"]
    rows = []
    for s in scenes:
        q = {k: S.get((s, "", k), float("nan")) for k in (
            "first_impact_time", "spray_max_after_impact", "spray_max_time", "inflow_end_time",
            "spray_max_after_inflow", "spray_final", "settle_time", "end_time", "wrong_order_final",
            "particles_lost_max", "particles_lost_final")}
        if not np.isfinite(q["spray_max_after_impact"]):
            target = "n/a"
        elif q["spray_max_after_impact"] < T["spray"]:
            target = "met"
        else:
            target = "after the pour only" if q["spray_max_after_inflow"] < T["spray"] else "not met"
        settle = fmt(q["settle_time"]) if np.isfinite(q["settle_time"]) else f"not settled by {fmt(q['end_time'])} s"
        rows.append((s, fmt(q["first_impact_time"]), fmt(q["spray_max_after_impact"]), fmt(q["spray_max_time"]),
                     fmt(q["inflow_end_time"]), fmt(q["spray_max_after_inflow"]), fmt(q["spray_final"]), target,
                     settle, fmt(q["wrong_order_final"]), fmt(q["particles_lost_max"]), fmt(q["particles_lost_final"])))
    md.append(_table(["Scene", "first impact [s]", "spray max after it", "at t [s]", "inflow ends [s]",
                      "spray max after both", "spray (last)", f"spray < {fmt(100 * T['spray'])} % after impact",
                      "settled at [s]", "wrong-order (last)", "lost (max)", "lost (last)"], rows))
    md.append("")
    md.append("Over time (every 0.5 s and at the extracted times; from `health.csv`; per phase: the share of that "
              "phase's particles that are spray):\n")
    rows = []
    for s in scenes:
        g = health[health.scene == s]
        if g.empty:
            continue
        per_frame = g.groupby("frame").first()
        t = per_frame["time"].to_numpy()
        want = set(np.round(np.arange(0.0, t.max() + 1e-9, 0.5), 6)) | set(config["scenes"][s].get("extract_times", []))
        keep = [k for k, tk in zip(per_frame.index, t) if any(abs(tk - w) < 1e-6 for w in want)]
        for k in keep:
            r = per_frame.loc[k]
            phases = ", ".join(f"{p.phase_name} {fmt(p.phase_spray_fraction)}"
                               for p in g[g.frame == k].itertuples())
            rows.append((s, fmt(r["time"]), fmt(r["spray_fraction"]), phases, fmt(r["wrong_order_fraction"]),
                         fmt(r["particles_lost"]), int(g[g.frame == k]["n_particles"].sum())))
    md.append(_table(["Scene", "t [s]", "spray", "spray per phase", "wrong-order", "lost", "particles"], rows))
    md.append("")
    return "\n".join(md)


def render_line(record: dict) -> str:
    """How a scene figure's panels were made, from its ``render.json``, in one sentence."""
    w, h = record["window_size"]
    if record["engine"] != "cycles":
        return f"Panels rasterised by PyVista (VTK, off-screen), {w} x {h} pixels; all of them in {fmt(record['seconds'])} s."
    wall = list(record["panel_seconds"].values())
    cpu = list(record["panel_cpu_seconds"].values())
    denoised = f"denoised by {record['denoiser']}" if record.get("denoiser") else "not denoised"
    return (f"Panels ray-traced by Blender's Cycles on the CPU ({record['threads']} threads), {w} x {h} pixels, "
            f"{record['samples']} samples per pixel, {denoised}; {len(wall)} panels, {fmt(np.median(wall))} s each "
            f"(median; longest {fmt(max(wall))} s; {fmt(np.median(cpu))} CPU-s), {fmt(record['seconds'])} s for the figure "
            "with Blender's start and the USD files.")


def _at_rest(S, scenes) -> str:
    """The table of issue 24's rest targets: each scene's last frame against ``THRESHOLDS["rest_*"]``."""
    T = THRESHOLDS
    out = [f"At rest in layers (the last frame): kinetic energy at most {fmt(100 * T['rest_kinetic'])} % of its "
           f"largest, wrong-order fraction at most {fmt(T['rest_wrong_order'])}, every interface between phases "
           f"adjacent in density at most {fmt(T['rest_interface'])}x the area of a flat interface across the "
           f"container at its height (the interface area of section *Definitions*, in the last extracted frame; "
           f"an emulsion has many times that), and no particle more than {fmt(ABOVE_SURFACE_D)} d above the fill "
           f"level (where the particles' volume n d^3 would stand at rest).\n"]
    rows = []
    for s in scenes:
        q = {k: S.get((s, "", k), float("nan")) for k in ("kinetic_energy_ratio_final", "wrong_order_final",
                                                         "interface_area_ratio_final", "above_surface_final")}
        limits = (T["rest_kinetic"], T["rest_wrong_order"], T["rest_interface"], T["rest_above_surface"])
        fails = [v > lim for v, lim in zip(q.values(), limits) if np.isfinite(v)]  # n/a (old tables) is no fail
        verdict = "not met" if any(fails) else ("met" if len(fails) == len(limits) else "n/a")
        rows.append((s, fmt(S.get((s, "", "end_time"))), *(fmt(v) for v in q.values()), verdict))
    out.append(_table(["Scene", "end [s]", "kinetic energy last / max", "wrong-order (last)",
                       "interface area / flat (worst pair)", f"particles above the surface + {fmt(ABOVE_SURFACE_D)} d",
                       "at rest"], rows))
    return "\n".join(out) + "\n"


def report_markdown(summary, interface, health, *, figures: dict, config: dict, scenes: dict, runtimes,
                    measure: MeasureParams, machine: dict, packages: dict, generated: str,
                    run_span: dict | None = None, renders: dict | None = None) -> tuple[str, list]:
    """The report's markdown and the claims it judges.

    Parameters
    ----------
    summary, interface, health : pandas.DataFrame
        ``summary.csv`` (method "" for per-scene quantities), ``interface.csv``, ``health.csv``.
    figures : dict
        Figure name (``figure_<scene>``, ``sections_<scene>``, ``closeups_<scene>``, ``plot_<name>``) -> path
        relative to the report.
    config : dict
        The pipeline config (shown in the report).
    scenes : dict
        Scene name -> mpfluids.scene.Scene as run (scale applied).
    runtimes : pandas.DataFrame
        Per rule: rule, jobs, total_s, max_s [s], max_rss_mb [MB] (may be empty).
    measure : mpfluids.metrics.params.MeasureParams
        The measure stage's parameters (stated in the definitions).
    machine : dict
        :func:`mpfluids.report.machine.machine_info`.
    packages : dict
        :func:`mpfluids.report.machine.package_versions`.
    generated : str
        When the report was generated (shown).
    renders : dict, optional
        Scene name -> its figure's render record (``render.json``: engine, settings, seconds;
        Cycles: seconds per panel), stated under the figure.

    Returns
    -------
    markdown : str
    claims : list of Claim
    """
    methods = list(config["methods"])
    multi = [s for s in scenes if scenes[s].n_phases >= 2]
    claims = evaluate_claims(summary, multi, methods)
    S = _lookup(summary)
    figs = figures
    m = measure.free_surface_margin
    margin, shell = ("one support radius h", "h") if m == 1 else (f"{fmt(m)} support radii h", f"{fmt(m)} h")

    md = []
    md.append("# mpfluids: measuring Wang et al. 2019 (Symmetry 11(6), 745)\n")
    md.append(f"Profile `{config.get('profile', '?')}`, results folder `{config['results']}`; generated "
              f"{generated} by `snakemake` "
              "(rule `report`). Every number below is read from the metrics tables in "
              f"`{config['results']}/measure/` (`summary.csv` and the tidy tables); none is typed by hand.\n")

    md.append("## Claims of the paper\n")
    md.append(_table(["#", "Claim", "What we measured", "Verdict", "Rule (thresholds in code)"],
                     [(c.number, c.text, c.measured, f"**{c.verdict}**", c.rule) for c in claims]))
    md.append("")
    md.append("Rules of the verdicts (thresholds in `mpfluids.report.build.THRESHOLDS`):\n")
    for c in claims:
        md.append(f"- Claim {c.number}: {c.rule}.")
    md.append(f"\nClaims 1 and 2 are about the baselines, not about one iso value: they are judged on the iso sweep "
              "(figure *Iso sweep* below), where the claim holds if **no** iso value closes the interface. The "
              "scene values at the default iso are quoted beside them. Claim 4 is judged by the normal noise at "
              "the particle scale, the metric that ranks the methods as the error against the true normals does "
              "on the lattice cases (`tests/metrics/test_metrics_smoothness.py`).\n")
    failed = [c for c in claims if c.verdict != CONFIRMED]
    if failed:
        md.append("Where a claim does not (fully) hold: " + "; ".join(
            f"claim {c.number} is **{c.verdict}**" for c in failed) + ". See the tables and figures below.\n")
    lost = {s: S.get((s, "", "particles_lost_max"), float("nan")) for s in scenes}
    if any(v > 0 for v in lost.values()):
        md.append("**Simulation health warning:** particles left the container in " + ", ".join(
            f"{s} (up to {fmt(v)} particles)" for s, v in lost.items() if v > 0) +
            ". Lost particles (outside the container by more than d/2) are left out of the surface "
            "reconstruction and of the interface metrics; claim 6 cannot be confirmed while particles leak.\n")

    md.append("## Definitions\n")
    md.append(
        "- **Inside the fluid**: one reconstruction of all particles as a single phase (symmetric colour field, "
        f"Eq. 22, at the calibrated iso {calibration.ISO_SYMMETRIC}), on each extraction's own grid.\n"
        f"- **Gap (void)**: the part of the fluid more than {margin} below the all-particle "
        "free surface, that no phase claims; attributed to the pair of the two nearest phases. The free-surface "
        f"shrink (samples within {shell} of the free surface) is not counted as gap; it is reported separately "
        "as the free-surface displacement.\n"
        "- **Overlap**: the part claimed by two or more phases (per pair: both claim it).\n"
        "- **Claimed**: where a phase's implicit function, interpolated trilinearly between the grid samples (as "
        f"marching cubes interpolates it), is positive; each sample stands for its cube, split into "
        f"{measure.subsamples}^3 points where its neighbours are claimed differently, so a gap thinner than one "
        "cell is measured at its width rather than as 0 or a whole cell.\n"
        "- **Thickness** = volume / liquid-liquid interface area, in particle diameters d; the a-b interface area is "
        f"the part of the symmetric reference surface of a where b's colour field exceeds {fmt(measure.contact_level)} "
        "(in contact), "
        "averaged with the same part of b's surface, on the same grid.\n"
        "- **Free-surface displacement**: per grid column, topmost crossing of the union of the method's phases "
        "minus that of the reference, median over columns, in d (negative: inside the reference).\n"
        "- **Volume error**: enclosed mesh volume / (n_k m_k / rho0_k) - 1 per phase.\n"
        "- **Normal noise** (smoothness at the particle scale): per vertex, the angle between its area-weighted "
        "normal and the area-weighted mean of the vertex normals of its own sheet of surface within one support "
        "radius h (the vertices of the same mesh within h that its edges reach without leaving that ball); "
        "RMS over the vertices weighted by their areas, over all phase meshes weighted by mesh area [deg]. 0 on a "
        "plane and on a sheet or layer thinner than 2h (a mean over the whole ball would take in its other side "
        "and call it 90 deg), h / (2R) rad on a sphere of radius R; it does not grow with the mesh resolution. "
        f"Vertices within {WALL_BAND:g} h of a container wall are left out: a pool's edge along a wall is a "
        "90-degree crease of the container's making, and within h of it the local mean mixes its two faces. "
        f"*Bulk* normal noise: the same over the pieces enclosing at least {BULK_PIECE_VOLUME:g} d^3.\n"
        "- **Separation**: fraction of (heavier, lighter) particle pairs with the heavier one higher: 0 layered by "
        "density, 1 reversed, about 0.5 mixed.\n"
        f"- **Iso values** used in the scenes: symmetric {calibration.ISO_SYMMETRIC} (calibrated on a resting lattice "
        "so that the flat free surface lies half a spacing beyond the top layer); anisotropic "
        f"{calibration.ISO_ANISOTROPIC} (that target is out of its reach, its centre smoothing pulls the surface in "
        f"by about 0.7 d even at the kernel tails: the floor {calibration.ISO_FLOOR}); multiphase uses the paper's "
        "eps = 0.01 on the signed field; partition its own all-phase iso, calibrated for its smoothed kernel centres (a flat free surface at the outer particles + d/2). "
        f"**Default-iso rule of the baselines** (section *Iso sweep*): {ISO_RULE}.\n")

    md.append("## Scenes against the paper (Tables 1 and 2)\n")
    rows = []
    for s, sc in scenes.items():
        paper = PAPER_SCENES.get(s, {})
        h0 = health[(health.scene == s) & (health.frame == health[health.scene == s].frame.max())]
        counts = ", ".join(f"{r.phase_name} {int(r.n_particles)}" for r in h0.itertuples())
        dens = ", ".join(f"{p.name} {fmt(p.rest_density)}" for p in sc.phases)
        lo, hi = sc.container.bounds()
        dom = f"{sc.raw['container']['shape']} [{', '.join(fmt(v) for v in lo)}] - [{', '.join(fmt(v) for v in hi)}] m"
        pc = ", ".join(f"{k} {v}" for k, v in paper.get("particles", {}).items())
        pd_ = ", ".join(f"{k} {v}" for k, v in paper.get("densities", {}).items())
        fig_ref = "-" if not paper else " / ".join(str(x) for x in (paper["figure"], paper["table"]) if x)
        rows.append((s, f"Fig. {fig_ref}", "particles (last frame)", counts, pc))
        rows.append(("", "", "rest density [kg/m^3]", dens, pd_))
        rows.append(("", "", "d / h [m]", f"{fmt(sc.particle_diameter)} / {fmt(sc.support_radius)}",
                     f"{paper.get('d', '-')} / {paper.get('h', '-')}"))
        rows.append(("", "", "domain", dom, paper.get("domain", "-")))
        rows.append(("", "", "scale / end time", f"{fmt(sc.scale)} / {fmt(config['scenes'][s].get('end', sc.end_time))} s",
                     "1 / not given"))
    md.append(_table(["Scene", "Paper", "Quantity", "This run", "Paper"], rows))
    md.append("")

    md.append("## Interface defects, free surface, volume and smoothness (per scene and method)\n")
    rows = []
    for s in scenes:
        for m in methods:
            rows.append((s, m, *(fmt(S.get((s, m, q))) for q in ("gap_thickness_d", "gap_thickness_max_d",
                                                                  "overlap_thickness_d", "overlap_thickness_max_d",
                                                                  "free_surface_median_d", "volume_error_min",
                                                                  "volume_error_max", "normal_noise_deg",
                                                                  "normal_noise_bulk_deg", "droplet_area_share",
                                                                  "droplet_sphericity",
                                                                  "self_intersecting_faces_max", "invalid_edges_max"))))
    md.append(_table(["Scene", "Method", "gap [d] mean", "gap [d] max", "overlap [d] mean", "overlap [d] max",
                      "free surface [d]", "volume error min", "volume error max", "normal noise [deg]",
                      "bulk normal noise [deg]", "droplets' area share", "droplet sphericity",
                      "self-intersecting faces (max)", "open or non-manifold edges (max)"],
                     rows))
    md.append(f"\nBulk normal noise: over the mesh pieces enclosing at least {BULK_PIECE_VOLUME:g} d^3 (droplets "
              "kept at their particles' volume are small and round, so noisier by this metric than inflated ones). "
              f"Droplets: the pieces under {BULK_PIECE_VOLUME:g} d^3, their share of the mesh area and their mean sphericity 36 pi V^2 / A^3 "
              "(1 for a sphere). "
              "Self-intersecting faces: faces of a phase mesh crossing another face of the same mesh that shares "
              "no vertex with them (the largest count of any frame); such meshes break booleans, remeshing and a "
              "renderer's volumes.")
    md.append("\nVolume error: mesh volume / particle volume - 1 over the phases and frames (negative: the mesh "
              "encloses less than the particles). The paper's `multiphase` is run as the paper describes it; its "
              "free-surface shrink and volume loss are the columns above.")
    md.append("")
    md.append("Per phase pair (mean over the extracted frames; from `interface.csv`):\n")
    pairs = interface.groupby(["scene", "method", "pair", "phase_a", "phase_b"])[
        ["gap_thickness_d", "overlap_thickness_d", "interface_area"]].mean().reset_index()
    md.append(_table(["Scene", "Method", "Pair", "gap [d]", "overlap [d]", "interface area [m^2]"],
                     [(r.scene, r.method, f"{r.phase_a}-{r.phase_b}", fmt(r.gap_thickness_d),
                       fmt(r.overlap_thickness_d), fmt(r.interface_area)) for r in pairs.itertuples()]))
    md.append("")

    sweeps = [sc for sc in SWEEP_SCENES.values() if any(k[0] == sc for k in S)]
    if sweeps:
        md.append("## Iso sweep: fair baselines\n")
        md.append("Gap and overlap of the per-phase baselines at every iso from 0.01 to 0.95 (log-spaced, denser "
                  "around 0.5), on a flat jittered two-layer lattice and on a committed realistic frame of this "
                  "project's two-phase dam break (`resources/frames/dam_break_2phase.h5`), from "
                  "`measure/iso_sweep.csv`. The minimum of gap + overlap over the sweep is what claims 1 and 2 are "
                  f"judged by. Default-iso rule: {ISO_RULE}; the rule's iso is the *best iso* on the lattice. The scene "
                  "tables above use the *current default iso*; where the rule's iso differs, the rows below give "
                  "the baseline's defects at the rule's iso. The sweep's resolution near 0.5 is 0.04.\n")
        rows = []
        for sc in sweeps:
            for m in methods:
                if (sc, m, "sweep_min_defect_d") in S:
                    rows.append((sc.replace("iso_sweep_", ""), m, *(fmt(S.get((sc, m, q))) for q in (
                        "sweep_default_iso", "sweep_best_iso", "sweep_min_defect_d", "sweep_best_gap_d",
                        "sweep_best_overlap_d", "sweep_best_free_surface_d"))))
        md.append(_table(["Case", "Method", "current default iso", "best iso (rule)", "min gap + overlap [d]",
                          "gap there [d]", "overlap there [d]", "free surface there [d]"], rows))
        md.append("")

    md.append("## Simulation health\n")
    md.append("The solver, its speed of sound (WCSPH: the stiffness; the compression goes as (u_max / c)^2) and what "
              "the model compresses: the largest rho/rho0 - 1 of any particle at any time step (the simulator's record; "
              "n/a for a run written before it kept one), and over the written frames the largest and the largest 99th "
              "percentile (per phase).\n")
    rows = []
    for s, sc in scenes.items():
        solver = sc.pressure_solver + (f" ({fmt(sc.density_tolerance)} target)" if sc.pressure_solver == "dfsph" else "")
        rows.append((s, solver, fmt(sc.speed_of_sound), *(fmt(S.get((s, "", q))) for q in (
            "steps_final", "density_error_max_steps", "density_error_max", "density_error_p99_max",
            "density_error_mean_final", "particles_lost_max", "wrong_order_initial", "wrong_order_final",
            "kinetic_energy_max", "kinetic_energy_final"))))
    md.append(_table(["Scene", "solver", "c [m/s]", "steps", "max rho/rho0 - 1 (every step)",
                      "max rho/rho0 - 1 (frames)", "99th percentile (frames)", "mean rho/rho0 - 1 (last, worst phase)",
                      "particles lost (max)", "wrong-order pairs (first)", "wrong-order pairs (last)",
                      "kinetic energy max [J]", "kinetic energy last [J]"], rows))
    md.append("")
    md.append(_at_rest(S, scenes))
    md.append(_health_over_time(S, health, scenes, config))

    md.append("## Figures\n")
    for s in scenes:
        if f"figure_{s}" in figs:
            md.append(f"### {s}\n\n![{s}]({figs[f'figure_{s}']})\n")
            if s in (renders or {}):
                md.append(render_line(renders[s]) + "\n")
        if f"sections_{s}" in figs:
            md.append(f"Cut-away (phase colours; gap magenta, overlap black, unclaimed within h of the free surface "
                      f"pale):\n\n![{s} sections]({figs[f'sections_{s}']})\n")
        if f"closeups_{s}" in figs:
            md.append("Close-ups of the last frame, every method at the same place: a patch of free surface (the "
                      "highest particle near the fluid's middle column) and one of interface (the lower phase's mesh "
                      f"only, under the highest pair of touching particles of two phases there):\n\n"
                      f"![{s} close-ups]({figs[f'closeups_{s}']})\n")
    for name, title in (("plot_defects", "Gap and overlap over time"), ("plot_health", "Simulation health over time"),
                        ("plot_density_contrast", "Density contrast (Figure 2)"),
                        ("plot_iso_sweep", "Iso sweep: gap and overlap of the baselines against iso")):
        if name in figs:
            md.append(f"### {title}\n\n![{title}]({figs[name]})\n")

    md.append("## Runtimes (Snakemake `benchmark:` files)\n")
    rt = runtimes.copy()
    if len(rt):
        rt["order"] = rt["rule"].map({r: i for i, r in enumerate(STAGE_ORDER)}).fillna(99)
        rt = rt.sort_values("order")
        md.append(_table(["Rule", "jobs", "total [s]", "longest job [s]", "max RSS [MB]"],
                         [(r.rule, r.jobs, fmt(r.total_s), fmt(r.max_s), fmt(r.max_rss_mb)) for r in rt.itertuples()]))
        md.append(f"\nSum of all jobs: {fmt(rt.total_s.sum())} s (the wall time is shorter where jobs ran in "
                  "parallel). The report rule itself is not included. For the solver's and the surface stage's "
                  "performance see [benchmarks/README.md](../../benchmarks/README.md).\n")
        if run_span and np.isfinite(run_span.get("busy_s", np.nan)):
            md.append(f"\n**Wall time: {run_span['busy_s'] / 60:.1f} min** in which at least one job ran (the union "
                      "of the jobs' intervals, from their benchmark files: the whole run's wall clock where every job "
                      "ran in one run; where some were rerun later, the idle time between the runs is left out).\n")
    mi = machine
    memory = f"{mi['memory_mb'] / 1024:.1f} GiB" if mi.get("memory_mb") else "unknown"
    md.append("## Machine, packages, config\n")
    md.append(f"- CPU: {mi['cpu']}, {mi['cores']} cores; memory {memory}; {mi['os']}; Python {mi['python']}")
    md.append("- Packages: " + ", ".join(f"{k} {v or 'not installed'}" for k, v in packages.items()))
    md.append("\nConfig used:\n\n```yaml\n" + yaml.safe_dump(config, sort_keys=False).rstrip() + "\n```\n")
    md.append("Summary quantities (`summary.csv`):\n")
    md.append(_table(["quantity", "meaning"], list(SUMMARY_QUANTITIES.items())))
    md.append("")

    return "\n".join(md) + "\n", claims
