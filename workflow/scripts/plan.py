"""Which jobs the pipeline runs: scenes, frames and methods from the validated config."""

from __future__ import annotations

from pathlib import Path

import yaml


#: Figure layout per paper scene: Fig. 7 one column per method (a row per frame), Fig. 8
#: rows anisotropic and multiphase, Fig. 9 a row per method.
FIGURE_DEFAULTS = {
    "dam_break_2phase": dict(number=7, rows="frames"),
    "cylinder_3phase": dict(number=8, rows="methods", methods=["anisotropic", "multiphase"]),
    "cocktail": dict(number=9, rows="methods"),
}


class Plan:
    def __init__(self, config: dict, *, root: Path):
        self.config = config
        self.root = Path(root)
        from mpfluids.scene import load_scene

        from mpfluids.surface import METHODS

        unknown = [m for m in config["methods"] if m not in METHODS]
        if unknown:
            raise ValueError(f"config: methods: unknown method(s) {unknown}; known: {sorted(METHODS)}")
        self._scenes = {}
        for name, entry in config["scenes"].items():
            path = self.root / entry["file"]
            if not path.is_file():
                raise ValueError(f"config: scenes.{name}.file: unknown scene, no scene file {path}")
            try:
                scene = load_scene(path, overrides={"scale": entry["scale"]})
            except ValueError as exc:
                raise ValueError(f"config: scenes.{name}: {exc}") from None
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

    def extract_kwargs(self, method: str) -> dict:
        """Keyword arguments of ``extract_surfaces`` for ``method`` from the config's ``extract`` section."""
        return dict(self.config.get("extract", {}).get(method, {}) or {})

    def runtime_minutes(self, stage: str, name: str) -> int:
        """Wall-time request for a cluster job [min]: from the config's ``resources`` or a default."""
        res = self.config.get("resources", {}).get(stage, {}) or {}
        return int(res.get("runtime", {"simulate": 120}.get(stage, 30)))

    # --- measure / render / report -------------------------------------------------

    def measure_option(self, key: str, default):
        return (self.config.get("measure", {}) or {}).get(key, default)

    def measure_jsons(self, out: str) -> list[str]:
        return [f"{out}/measure/frames/{s}/{m}/{f}.json" for s in self._scenes for m in self.config["methods"]
                for f in self.frames(s)]

    def health_csvs(self, out: str) -> list[str]:
        return [f"{out}/measure/health/{s}.csv" for s in self._scenes]

    def scene_extract_dirs(self, out: str, name: str) -> list[str]:
        """Extraction directories of a scene, methods outer, frames inner (the render script relies on it)."""
        return [f"{out}/extract/{name}/{m}/{f}" for m in self.config["methods"] for f in self.frames(name)]

    def scene_sections(self, out: str, name: str) -> list[str]:
        return [f"{out}/measure/frames/{name}/{m}/{f}.section.npz" for m in self.config["methods"]
                for f in self.frames(name)]

    def figure(self, name: str) -> dict:
        """Panel layout of a scene's figure: the config's ``figure`` entry over the defaults per paper scene."""
        defaults = FIGURE_DEFAULTS.get(name, dict(number=None, rows="methods"))
        fig = {**defaults, **(self.scene(name).get("figure", {}) or {})}
        methods = [m for m in fig.get("methods") or self.config["methods"] if m in self.config["methods"]]
        number = fig.get("number")
        label = f"Figure {number} (paper): " if number else ""
        return dict(rows=fig["rows"], methods=methods or list(self.config["methods"]),
                    all_methods=list(self.config["methods"]), frames=self.frames(name),
                    number=number, title=f"{label}{name}")

    def scene_object(self, name: str):
        """The :class:`mpfluids.scene.Scene` as run (scale applied)."""
        return self._scenes[name][1]

    def scene_names(self) -> list[str]:
        return list(self._scenes)

    def report_inputs(self, out: str) -> dict:
        files = {name: f"{out}/measure/{name}.csv" for name in ("interface", "surfaces", "phases", "health",
                                                                 "summary", "density_contrast")}
        files["dataset"] = f"{out}/measure/metrics.nc"
        for s in self._scenes:
            files[f"figure_{s}"] = f"{out}/render/{s}/figure.png"
            files[f"sections_{s}"] = f"{out}/render/{s}/sections.png"
        for p in ("defects", "health", "density_contrast"):
            files[f"plot_{p}"] = f"{out}/render/plots/{p}.png"
        return files

    def all_meshes(self, out: str) -> list[str]:
        return [f"{out}/extract/{s}/{m}/{f}" for s in self._scenes for m in self.config["methods"] for f in self.frames(s)]
