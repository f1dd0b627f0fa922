#!/usr/bin/env python
"""Write the tables of benchmarks/README.md from benchmarks/results/*.json (no number typed by hand)."""

from __future__ import annotations

import json
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
START, END = "<!-- results:start -->", "<!-- results:end -->"


def sph_table(data: dict) -> str:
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
    lines = [f"**Scaling** (`bench_scaling.py`; {data['threads']} threads, interfacial tension on)", "",
             "| particles | ns per particle-step | vs 40k | peak memory per particle [B] | extraction [us/particle] |",
             "|---:|---:|---:|---:|---:|"]
    for r in data["rows"]:
        ext = f"{r['extract_us_per_particle']:.2f}" if "extract_us_per_particle" in r else "n/a"
        lines.append(f"| {r['n_particles']:,} | {r['ns_per_particle_step']:.0f} | {r['time_ratio_vs_40k']:.2f} "
                     f"| {r['bytes_per_particle']:.0f} | {ext} |")
    return "\n".join(lines)


def main():
    parts = []
    for name, fn in (("sph.json", sph_table), ("scaling.json", scaling_table)):
        p = HERE / "results" / name
        if p.exists():
            parts.append(fn(json.loads(p.read_text())))
    for name in ("surface.json", "extract.json"):
        if (HERE / "results" / name).exists():
            parts.append(f"Surface extraction: see `results/{name}` (written by its benchmark script).")
    readme = HERE / "README.md"
    text = readme.read_text()
    block = f"{START}\n" + "\n\n".join(parts) + f"\n{END}"
    text = re.sub(re.escape(START) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    readme.write_text(text)
    print(block)


if __name__ == "__main__":
    main()
