#!/usr/bin/env python
"""Write the tables of benchmarks/README.md from benchmarks/results/*.json (no number typed by hand)."""

from __future__ import annotations

import json
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
START, END = "<!-- results:start -->", "<!-- results:end -->"


def sph_table(data: dict) -> str:
    """Markdown table (str) of ``results/sph.json`` (``data``: its ``machine``, ``threads``, ``dt``, ``rows``)."""
    m = data["machine"]
    lines = [f"**Simulation** (`bench_sph.py`; {m['cpu']}, {data['threads']} threads, fixed dt {data['dt']} s)", "",
             "| particles | ours, tension off [M particle-steps/s] | ours, tension on | SPlisHSPlasH WCSPH | ratio off | ratio on |",
             "|---:|---:|---:|---:|---:|---:|"]
    for r in data["rows"]:
        off, on, peer = r["ours_tension_off"], r["ours_tension_on"], r["splishsplash"]
        p = f"{peer['particle_steps_per_s'] / 1e6:.3f}" if peer else "n/a"
        lines.append(f"| {off['n_particles']:,} | {off['particle_steps_per_s'] / 1e6:.3f} | {on['particle_steps_per_s'] / 1e6:.3f} "
                     f"| {p} | {off['ratio_vs_peer']:.2f} | {on['ratio_vs_peer']:.2f} |")
    return "\n".join(lines)


def scaling_table(data: dict) -> str:
    """Markdown table (str) of ``results/scaling.json`` (``data``: its ``threads`` and ``rows``)."""
    lines = [f"**Scaling** (`bench_scaling.py`; {data['threads']} threads, interfacial tension on)", "",
             "| particles | ns per particle-step | vs 40k | peak memory per particle [B] | extraction [us/particle] |",
             "|---:|---:|---:|---:|---:|"]
    for r in data["rows"]:
        ext = f"{r['extract_us_per_particle']:.2f}" if "extract_us_per_particle" in r else "n/a"
        lines.append(f"| {r['n_particles']:,} | {r['ns_per_particle_step']:.0f} | {r['time_ratio_vs_40k']:.2f} "
                     f"| {r['bytes_per_particle']:.0f} | {ext} |")
    return "\n".join(lines)


def surface_table(data: dict) -> str:
    """Markdown table (str) of ``results/surface.json`` (``data``: its ``meta`` and ``results``)."""
    meta = data["meta"]
    lines = [f"**Surface extraction** (`bench_surface.py`; {meta['machine']['cpu']}, {meta['numba_threads']} threads, "
             f"{meta['statistic']} of {meta['reps']}; seconds, triangles summed over phases, peak memory growth [MiB])", "",
             "| particle set | ours symmetric | pysplashsurf | ratio | one phase: ours / pysplashsurf | anisotropic "
             "| multiphase | 3 phases: multiphase / symmetric |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]

    def cell(run):
        mem = f", {run['peak_memory_mib']:.0f} MiB" if run.get("peak_memory_mib") is not None else ""
        return f"{run['seconds']:.2f} s ({sum(run['triangles']):,}{mem})"

    for r in data["results"]:
        runs, q = r["runs"], r["ratios"]
        pss, pss1 = runs.get("pysplashsurf"), runs.get("pysplashsurf_1")
        one = (f"{runs['symmetric_1']['seconds']:.2f} / {pss1['seconds']:.2f} s "
               f"= {q['symmetric_1_over_pysplashsurf_1']:.2f}") if pss1 else "n/a"
        lines.append(f"| {r['name']} ({r['n_particles']:,}) | {cell(runs['symmetric'])} | "
                     f"{cell(pss) if pss else 'n/a'} | "
                     f"{q['symmetric_over_pysplashsurf'] if q['symmetric_over_pysplashsurf'] is not None else 'n/a'} | "
                     f"{one} | {cell(runs['anisotropic'])} | {cell(runs['multiphase'])} | "
                     f"{runs['multiphase_3']['seconds']:.2f} / {runs['symmetric_3']['seconds']:.2f} s "
                     f"= {q['multiphase_3_over_symmetric_3']:.2f} |")
    return "\n".join(lines)


def main():
    """Write the tables of the result files that exist between the README's result markers."""
    parts = []
    for name, fn in (("sph.json", sph_table), ("surface.json", surface_table), ("scaling.json", scaling_table)):
        p = HERE / "results" / name
        if p.exists():
            parts.append(fn(json.loads(p.read_text())))
    readme = HERE / "README.md"
    text = readme.read_text()
    block = f"{START}\n" + "\n\n".join(parts) + f"\n{END}"
    text = re.sub(re.escape(START) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    readme.write_text(text)
    print(block)


if __name__ == "__main__":
    main()
