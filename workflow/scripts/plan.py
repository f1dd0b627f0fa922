"""Which jobs the pipeline runs: scenes, frames and methods from the validated config."""

from __future__ import annotations

from pathlib import Path

import yaml


class Plan:
    def __init__(self, config: dict, *, root: Path):
        self.config = config
        self.root = Path(root)
        from mpfluids.scene import load_scene

        self._scenes = {}
        for name, entry in config["scenes"].items():
            path = self.root / entry["file"]
            scene = load_scene(path, overrides={"scale": entry["scale"]})
            end = entry.get("end", scene.end_time)
            times = entry["extract_times"]
            bad = [t for t in times if t > end + 1e-9]
            if bad:
                raise ValueError(f"config: scenes.{name}.extract_times: {bad} beyond the simulation's end {end} s")
            self._scenes[name] = (entry, scene, end)

    def scene(self, name: str) -> dict:
        return self._scenes[name][0]

    def scene_file(self, name: str) -> str:
        return str(self.root / self._scenes[name][0]["file"])

    def end_time(self, name: str) -> float:
        return self._scenes[name][2]

    def frames(self, name: str) -> list[int]:
        entry, scene, _ = self._scenes[name]
        return [int(round(t / scene.frame_interval)) for t in entry["extract_times"]]

    def extract_options(self, method: str) -> str:
        opts = self.config.get("extract", {}).get(method, {}) or {}
        return " ".join(f"--{k.replace('_', '-')} {v}" for k, v in opts.items())

    def all_meshes(self, out: str) -> list[str]:
        return [f"{out}/extract/{s}/{m}/{f}" for s in self._scenes for m in self.config["methods"] for f in self.frames(s)]
