"""Which jobs the workflow runs: scenes, frames and methods from the validated config.

The Snakefile builds one :class:`Plan` when it loads; every mistake in the config that the
JSON schema cannot see (a scene file that does not exist or does not validate, a frame
beyond the simulation's end, an unknown method, a misspelt or out-of-range key under
``extract:`` or ``measure:``) is refused here, before any job runs, naming the key.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import yaml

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

    def scene_digest(self, name: str) -> str:
        """SHA-256 (16 hex digits) of what the scene file says, not how: its parsed YAML with
        sorted keys, so that a comment or a layout change does not re-run the simulation and
        a changed value does (the workflow's simulate rule takes the file as ``ancient`` input
        and this as a parameter)."""
        content = yaml.safe_load(Path(self.scene_file(name)).read_text())
        canonical = json.dumps(content, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(canonical.encode()).hexdigest()[:16]

    def end_time(self, name: str) -> float:
        return self._scenes[name][2]

    def frames(self, name: str) -> list[int]:
        entry, scene, _ = self._scenes[name]
        return [int(round(t / scene.frame_interval)) for t in entry["extract_times"]]

    def extract_params(self, method: str) -> ExtractParams:
        """The checked extraction parameters of ``method`` (the config's ``extract.<method>`` over the defaults)."""
        return self._extract[method]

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
