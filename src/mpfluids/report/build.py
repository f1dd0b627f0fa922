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

from ..metrics.params import MeasureParams
from ..metrics.summary import SUMMARY_QUANTITIES
from ..render.paper import PAPER_SCENES
from ..surface import calibration

__all__ = ["THRESHOLDS", "STAGE_ORDER", "Claim", "evaluate_claims", "claims_table", "fmt", "report_markdown"]

#: Verdict thresholds (thicknesses in particle diameters d).
THRESHOLDS = dict(
    defect_present=0.05,   # a gap/overlap thicker than 0.05 d counts as present
    defect_absent=0.05,    # ... and thinner than 0.05 d as absent
    smoother_ratio=0.9,    # roughness at most 0.9 x the symmetric one counts as smoother
    density_sharp=0.02,    # modified density within 2 % of rho0 next to the interface: jump kept
    density_smeared=0.10,  # standard density off by more than 10 %: smeared
    layered=0.10,          # heavier-above-lighter pair fraction below 0.10 in the last frame: layered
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
    """The paper's six claims, each with what we measured and a verdict by :data:`THRESHOLDS`.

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
    # 1 symmetric: overlaps and voids
    if "symmetric" in methods:
        keys = [(s, "symmetric", q) for s in scenes for q in ("gap_thickness_d", "overlap_thickness_d")]
        ok = [s for s in scenes if has_interface(s, "symmetric")]
        flags = [val(s, "symmetric", "gap_thickness_d") > T["defect_present"] for s in ok] + \
                [val(s, "symmetric", "overlap_thickness_d") > T["defect_present"] for s in ok]
        claims.append(Claim(1, "Symmetric kernels leave overlaps and voids at the interfaces (Fig. 7a)",
                            quote(keys), verdict(flags),
                            f"gap and overlap each > {T['defect_present']} d in every scene{note}", keys))
    # 2 anisotropic per phase: voids
    if "anisotropic" in methods:
        keys = [(s, "anisotropic", "gap_thickness_d") for s in scenes]
        flags = [val(s, "anisotropic", "gap_thickness_d") > T["defect_present"] for s in scenes
                 if has_interface(s, "anisotropic")]
        claims.append(Claim(2, "Per-phase anisotropic kernels leave noticeable voids at the interfaces (Figs. 7b, 8a)",
                            quote(keys), verdict(flags), f"gap > {T['defect_present']} d in every scene{note}", keys))
    # 3 multiphase: neither
    if "multiphase" in methods:
        keys = [(s, "multiphase", q) for s in scenes for q in ("gap_thickness_d", "overlap_thickness_d")]
        flags = [max(val(s, "multiphase", "gap_thickness_d"), val(s, "multiphase", "overlap_thickness_d"))
                 < T["defect_absent"] for s in scenes if has_interface(s, "multiphase")]
        claims.append(Claim(3, "The multiphase method has neither voids nor overlaps (Figs. 7c, 8b)",
                            quote(keys), verdict(flags),
                            f"gap and overlap both < {T['defect_absent']} d in every scene{note}", keys))
    # 4 smoother than symmetric
    others = [m for m in ("anisotropic", "multiphase") if m in methods]
    if "symmetric" in methods and others:
        keys = [(s, m, "roughness_deg") for s in scenes for m in ["symmetric"] + others]
        flags = [val(s, m, "roughness_deg") <= T["smoother_ratio"] * val(s, "symmetric", "roughness_deg")
                 for s in scenes for m in others]
        claims.append(Claim(4, "Anisotropic and multiphase surfaces are smoother than symmetric ones",
                            quote(keys), verdict(flags),
                            f"RMS normal angle <= {T['smoother_ratio']} x symmetric, every scene and method", keys))
    # 5 density contrast
    keys = [("density_contrast", "", "modified_max_error"), ("density_contrast", "", "standard_max_error")]
    mod, std = val(*keys[0]), val(*keys[1])
    flags = [mod < T["density_sharp"], std > T["density_smeared"]]
    claims.append(Claim(5, "The modified density keeps the density jump at an interface; the standard one smears it (Fig. 2)",
                        f"max abs(rho/rho0 - 1) within h of a 1000/200 interface: modified {fmt(mod)}, standard {fmt(std)}",
                        verdict(flags),
                        f"modified < {T['density_sharp']} and standard > {T['density_smeared']}", keys))
    # 6 layering
    sim_scenes = sorted({k[0] for k in S if k[2] == "wrong_order_final"})
    keys = [(s, "", q) for s in sim_scenes for q in ("wrong_order_initial", "wrong_order_final", "layer_order_final",
                                                     "particles_lost_max")]
    flags = [val(s, "", "wrong_order_final") < T["layered"] and val(s, "", "layer_order_final") == 1.0
             and val(s, "", "particles_lost_max") == 0 for s in sim_scenes]
    v = verdict(flags)
    if v == NOT and any(val(s, "", "wrong_order_final") < val(s, "", "wrong_order_initial") for s in sim_scenes):
        v = PARTLY  # moving towards layering without reaching it
    parts = [f"{s}: wrong-order pairs {fmt(val(s, '', 'wrong_order_initial'))} -> {fmt(val(s, '', 'wrong_order_final'))}, "
             f"layered by density {'yes' if val(s, '', 'layer_order_final') == 1.0 else 'no'}, "
             f"particles lost {fmt(val(s, '', 'particles_lost_max'))}" for s in sim_scenes]
    claims.append(Claim(6, "Lighter phases float and the fluids settle in layers by density (Figs. 7 to 9)",
                        "; ".join(parts), v,
                        f"last-frame wrong-order fraction < {T['layered']}, mean heights ordered by density and "
                        "no particle lost, every scene (partly: closer to layered than at the start)", keys))
    return claims


_QNAME = {"gap_thickness_d": "gap", "overlap_thickness_d": "overlap", "roughness_deg": "roughness [deg]"}


#: Rules in pipeline order (the runtimes table).
STAGE_ORDER = ["simulate", "extract", "measure_frame", "measure_health", "measure_density_contrast",
                "measure_tables", "render_scene", "render_sections", "render_plots"]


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


def report_markdown(summary, interface, health, *, figures: dict, config: dict, scenes: dict, runtimes,
                    measure: MeasureParams, machine: dict, packages: dict, generated: str) -> tuple[str, list]:
    """The report's markdown and the claims it judges.

    Parameters
    ----------
    summary, interface, health : pandas.DataFrame
        ``summary.csv`` (method "" for per-scene quantities), ``interface.csv``, ``health.csv``.
    figures : dict
        Figure name (``figure_<scene>``, ``sections_<scene>``, ``plot_<name>``) -> path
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
        "- **Roughness**: RMS angle between area-weighted vertex normals across every mesh edge [deg].\n"
        "- **Separation**: fraction of (heavier, lighter) particle pairs with the heavier one higher: 0 layered by "
        "density, 1 reversed, about 0.5 mixed.\n"
        f"- **Iso values**: symmetric {calibration.ISO_SYMMETRIC} (calibrated on a resting lattice so that the flat "
        "free surface lies half a spacing beyond the top layer); anisotropic "
        f"{calibration.ISO_ANISOTROPIC}: it **could not be calibrated** to that target (its centre smoothing pulls "
        f"the surface in by about 0.7 d even at the kernel tails) and uses the floor {calibration.ISO_FLOOR}; "
        "multiphase uses the paper's eps = 0.01 on the signed field.\n")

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
                                                                  "free_surface_median_d", "volume_error_max_abs",
                                                                  "roughness_deg"))))
    md.append(_table(["Scene", "Method", "gap [d] mean", "gap [d] max", "overlap [d] mean", "overlap [d] max",
                      "free surface [d]", "max abs volume error", "roughness [deg]"], rows))
    md.append("")
    md.append("Per phase pair (mean over the extracted frames; from `interface.csv`):\n")
    pairs = interface.groupby(["scene", "method", "pair", "phase_a", "phase_b"])[
        ["gap_thickness_d", "overlap_thickness_d", "interface_area"]].mean().reset_index()
    md.append(_table(["Scene", "Method", "Pair", "gap [d]", "overlap [d]", "interface area [m^2]"],
                     [(r.scene, r.method, f"{r.phase_a}-{r.phase_b}", fmt(r.gap_thickness_d),
                       fmt(r.overlap_thickness_d), fmt(r.interface_area)) for r in pairs.itertuples()]))
    md.append("")

    md.append("## Simulation health\n")
    rows = []
    for s in scenes:
        rows.append((s, *(fmt(S.get((s, "", q))) for q in ("particles_lost_max", "density_error_max",
                                                            "density_error_mean_final", "wrong_order_initial",
                                                            "wrong_order_final", "kinetic_energy_max",
                                                            "kinetic_energy_final"))))
    md.append(_table(["Scene", "particles lost (max)", "max rho/rho0 - 1", "mean rho/rho0 - 1 (last, worst phase)",
                      "wrong-order pairs (first)", "wrong-order pairs (last)", "kinetic energy max [J]",
                      "kinetic energy last [J]"], rows))
    md.append("")

    md.append("## Figures\n")
    for s in scenes:
        if f"figure_{s}" in figs:
            md.append(f"### {s}\n\n![{s}]({figs[f'figure_{s}']})\n")
        if f"sections_{s}" in figs:
            md.append(f"Cut-away (phase colours; gap magenta, overlap black, unclaimed within h of the free surface "
                      f"pale):\n\n![{s} sections]({figs[f'sections_{s}']})\n")
    for name, title in (("plot_defects", "Gap and overlap over time"), ("plot_health", "Simulation health over time"),
                        ("plot_density_contrast", "Density contrast (Figure 2)")):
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
