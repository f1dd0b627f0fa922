"""Which jobs the workflow runs: scenes, frames and methods from the validated config.

The Snakefile builds one :class:`Plan` when it loads; every mistake in the config that the
JSON schema cannot see (a scene file that does not exist or does not validate, a frame
beyond the simulation's end, an unknown method, a misspelt or out-of-range key under
``extract:`` or ``measure:``) is refused here, before any job runs, naming the key.
"""

from __future__ import annotations

from pathlib import Path

from ..metrics.params import MeasureParams
from ..render.paper import figure_layout
from ..scene import load_scene
from ..surface import METHODS, ExtractParams

__all__ = ["Plan"]


class Plan:
    """Scenes x methods x frames of one config (already checked against the workflow's schema).

    Parameters
    ----------
    config : dict
        The workflow's config (``config/*.yaml``).
    root : path
        The repository root: scene files are relative to it.
    source : str
        Name of the config in error messages (e.g. the config file).
    """

    def __init__(self, config: dict, *, root: Path, source: str = "config"):
        self.config = config
        self.root = Path(root)
        unknown = [m for m in config["methods"] if m not in METHODS]
        if unknown:
            raise ValueError(f"{source}: methods: unknown method(s) {unknown}; known: {sorted(METHODS)}")
        extract = config.get("extract", {}) or {}
        bad = sorted(set(extract) - set(METHODS))
        if bad:
            raise ValueError(f"{source}: extract: unknown method(s) {bad}; known: {sorted(METHODS)}")
        self._extract = {m: ExtractParams.from_mapping(extract.get(m) or {}, where=f"{source}: extract.{m}")
                         for m in METHODS}
        self.measure_params = MeasureParams.from_mapping(config.get("measure") or {}, where=f"{source}: measure")
        self._scenes = {}
        for name, entry in config["scenes"].items():
            path = self.root / entry["file"]
            if not path.is_file():
                raise ValueError(f"{source}: scenes.{name}.file: unknown scene, no scene file {path}")
            try:
                scene = load_scene(path, overrides={"scale": entry["scale"]})
            except ValueError as exc:
                raise ValueError(f"{source}: scenes.{name}: {exc}") from None
            end = entry.get("end", scene.end_time)
            times = entry["extract_times"]
            late = [t for t in times if t > end + 1e-9]
            if late:
                raise ValueError(f"{source}: scenes.{name}.extract_times: {late} beyond the simulation's end {end} s")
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

    def extract_params(self, method: str) -> ExtractParams:
        """The checked extraction parameters of ``method`` (the config's ``extract.<method>`` over the defaults)."""
        return self._extract[method]

    def runtime_minutes(self, stage: str, name: str) -> int:
        """Wall-time request for a cluster job [min]: from the config's ``resources`` or a default."""
        res = self.config.get("resources", {}).get(stage, {}) or {}
        return int(res.get("runtime", {"simulate": 120}.get(stage, 30)))

    # --- measure / render / report -------------------------------------------------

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
        defaults = figure_layout(name)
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
