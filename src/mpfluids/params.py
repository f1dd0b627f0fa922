"""Parameter specs: the one machinery behind every parameter dataclass a user sets.

A parameter class is a frozen, keyword-only dataclass deriving from :class:`Params`, each
field made by :func:`spec` (default, unit, range with open or closed ends, methods, help,
command-line flag). From the specs alone come the validation (on construction and in
:meth:`Params.from_mapping`, whose errors name where, the key and the allowed range), the
table of :meth:`Params.describe`, the command-line flags and their help
(:meth:`Params.add_arguments`, :meth:`Params.from_args`). Only the standard library is
imported, so that building a command's parser costs no numerics.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["Params", "Spec", "spec"]

_KINDS = ("bool", "int", "indices", "float")


def spec(default, *, unit: str, help: str, gt=None, ge=None, lt=None, le=None, methods=None, flag=None):
    """A parameter field: its default and spec, for a :class:`Params` dataclass.

    Parameters
    ----------
    default
        The default value; None makes the parameter optional (None: the library resolves it).
    unit : str
        Unit, e.g. ``"m"``; ``"1"`` dimensionless, ``""`` none (bools, indices).
    help : str
        One line: what it sets (and, for an optional one, what None resolves to).
    gt, ge, lt, le : float, optional
        The range: open (``gt``, ``lt``) or closed (``ge``, ``le``) ends; at most one of
        each pair. Numeric fields only.
    methods : tuple of str, optional
        The methods that use it (None: every one, or the class has no methods).
    flag : str, optional
        Its command-line flag (default ``--`` and the name, ``_`` as ``-``, trailing ``_`` dropped).

    Returns
    -------
    dataclasses.Field
    """
    if gt is not None and ge is not None or lt is not None and le is not None:
        raise TypeError("give at most one of gt/ge and one of lt/le")
    return dataclasses.field(default=default, metadata={"spec": dict(
        unit=unit, help=help, gt=gt, ge=ge, lt=lt, le=le, methods=None if methods is None else tuple(methods),
        flag=flag)})


@dataclass(frozen=True)
class Spec:
    """One parameter as declared by :func:`spec`, with its name and kind.

    Attributes
    ----------
    name : str
    kind : str
        ``"bool"``, ``"int"``, ``"indices"`` (a tuple of distinct integers >= 0) or ``"float"``.
    default : object
    unit, help : str
    gt, ge, lt, le : float or None
        Open and closed ends of the range.
    methods : tuple of str or None
    flag : str
        The command-line flag.
    """

    name: str
    kind: str
    default: Any
    unit: str
    help: str
    gt: float | None
    ge: float | None
    lt: float | None
    le: float | None
    methods: tuple | None
    flag: str

    @property
    def optional(self) -> bool:
        """None is allowed (and is the default): the library resolves it."""
        return self.default is None

    @property
    def minimum(self):
        """The lower end (open or closed), or None."""
        return self.ge if self.gt is None else self.gt

    @property
    def maximum(self):
        """The upper end (open or closed), or None."""
        return self.le if self.lt is None else self.lt

    def bounds_text(self) -> str:
        """The range as inequalities, e.g. ``"> 0 and <= 1"``; ``""`` when unbounded."""
        parts = [f"{op} {value:g}" for op, value in ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le))
                 if value is not None]
        return " and ".join(parts)

    def range_text(self, *, with_null: bool = True) -> str:
        """The allowed values as the help and the docs print them.

        Parameters
        ----------
        with_null : bool
            Append ", or null (default)" for an optional parameter (the config's and the API's
            spelling; a command-line flag is optional by being left out).

        Returns
        -------
        str, e.g. ``"> 0 and <= 1"``, ``"integer >= 0, or null (default)"``, ``"true or false"``.
        """
        bounds = self.bounds_text()
        text = {"bool": "true or false", "indices": "a permutation of indices (distinct integers >= 0)",
                "int": f"integer {bounds}" if bounds else "integer", "float": bounds or "any number"}[self.kind]
        return text + (", or null (default)" if with_null and self.optional else "")

    def allowed_text(self, *, with_null: bool = True) -> str:
        """The allowed values as errors state them: the range, the kind and the unit."""
        bounds = self.bounds_text()
        text = {"int": "an integer", "float": "a finite number"}.get(self.kind)
        text = self.range_text(with_null=False) if text is None else text + (f" {bounds}" if bounds else "")
        unit = f" [{self.unit}]" if self.unit not in ("", "1") else ""
        return text + unit + (", or null (default)" if with_null and self.optional else "")

    def check(self, value, *, where: str):
        """``value`` if allowed, converted to the kind (float, int, tuple of int).

        Raises
        ------
        ValueError
            ``"<where>: <name> = <value>: allowed <range> [<unit>]"``.
        """
        if value is None and self.optional:
            return None
        out = _converted(self.kind, value)
        if out is None or not self._in_range(out):
            raise ValueError(f"{where}: {self.name} = {value!r}: allowed {self.allowed_text()}")
        return out

    def check_flag(self, value):
        """:meth:`check` of a command-line value; the error names the flag: ``"--iso 1.0: allowed ..."``."""
        try:
            return self.check(value, where="")
        except ValueError:
            shown = ",".join(map(str, value)) if self.kind == "indices" else value
            raise ValueError(f"{self.flag} {shown}: allowed {self.allowed_text(with_null=False)}") from None

    def _in_range(self, x) -> bool:
        if self.kind not in ("int", "float"):
            return True
        return ((self.gt is None or x > self.gt) and (self.ge is None or x >= self.ge)
                and (self.lt is None or x < self.lt) and (self.le is None or x <= self.le))

    def help_text(self) -> str:
        """The flag's help: what it sets, [unit], (range), (default), (methods)."""
        parts = [self.help]
        if self.unit not in ("", "1"):
            parts.append(f"[{self.unit}]")
        if self.kind in ("int", "float") and self.bounds_text():
            parts.append(f"({self.range_text(with_null=False)})")
        if not self.optional:  # an optional one's help says what None resolves to
            parts.append(f"(default: {self.default})")
        if self.methods:
            parts.append(f"(methods: {', '.join(self.methods)})")
        return " ".join(parts)


def _converted(kind: str, value):
    """``value`` as ``kind`` (float, int, tuple of int, bool), or None if it is not one."""
    if kind == "bool":
        return value if isinstance(value, bool) else None
    if kind == "indices":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            return None
        items = [_converted("int", k) for k in value]
        if any(k is None or k < 0 for k in items) or len(set(items)) != len(items):
            return None
        return tuple(items)
    # Numbers: Python's and numpy's scalars (anything with __float__), never a bool or a string.
    if isinstance(value, (bool, str, bytes)) or not hasattr(value, "__float__"):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(x):
        return None
    if kind == "int":
        return int(x) if x.is_integer() else None
    return x


def _kind(f: dataclasses.Field) -> str:
    # Annotations are strings under `from __future__ import annotations`: "float | None", "int", ...
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    for prefix, kind in (("bool", "bool"), ("int", "int"), ("tuple", "indices"), ("float", "float")):
        if t.startswith(prefix):
            return kind
    raise TypeError(f"{f.name}: a parameter is a bool, int, float or tuple of int, not {t}")


class Params:
    """Base of the parameter dataclasses (``@dataclass(frozen=True, kw_only=True)``, fields by :func:`spec`).

    Every field is checked and converted to its kind on construction; the class methods
    read the specs.
    """

    def __post_init__(self):
        self.validate()

    def validate(self, *, where: str | None = None) -> None:
        """Check every field (and convert it: float, int, tuple of int).

        Parameters
        ----------
        where : str, optional
            What is checked, for the message (default: the class name).

        Raises
        ------
        ValueError
            Naming ``where``, the key, its value and the allowed range.
        """
        where = where or type(self).__name__
        for name, s in self.specs().items():
            # frozen: the converted value replaces the given one as dataclass' own __init__ would set it
            object.__setattr__(self, name, s.check(getattr(self, name), where=where))

    @classmethod
    def specs(cls) -> dict:
        """Field name -> :class:`Spec`, in field order."""
        own = cls.__dict__.get("_specs")
        if own is None:
            own = {}
            for f in dataclasses.fields(cls):
                md = dict(f.metadata["spec"])
                flag = md.pop("flag") or "--" + f.name.rstrip("_").replace("_", "-")
                own[f.name] = Spec(name=f.name, kind=_kind(f), default=f.default, flag=flag, **md)
            cls._specs = own  # cached on the class itself, one per parameter class
        return dict(own)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None, *, where: str):
        """Parameters from a mapping (a config section, keyword arguments); unset keys keep their defaults.

        Parameters
        ----------
        mapping : mapping of str to value, or None
            Field names and values.
        where : str
            What the mapping is, named in errors (e.g. ``"config.yaml: extract: multiphase"``).

        Raises
        ------
        ValueError
            Naming ``where``, the bad key and the allowed keys (unknown key), or the key, its
            value and the allowed range (wrong type, out of range).
        """
        mapping = dict(mapping or {})
        specs = cls.specs()
        unknown = [k for k in mapping if k not in specs]
        if unknown:
            close = {k: difflib.get_close_matches(str(k), list(specs), n=1) for k in unknown}
            hints = "".join(f" ({k!r}: did you mean {m[0]!r}?)" for k, m in close.items() if m)
            raise ValueError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}{hints}; "
                             f"allowed: {', '.join(specs)}")
        return cls(**{k: specs[k].check(v, where=where) for k, v in mapping.items()})

    @classmethod
    def describe(cls) -> list:
        """The parameters as a table, for help and documentation.

        Returns
        -------
        list of tuple (name, kind, default, unit, range text, help), one per field, in field order.
        """
        return [(s.name, s.kind, s.default, s.unit, s.range_text(), s.help) for s in cls.specs().values()]

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser, *, title: str) -> None:
        """One flag per parameter, in a group ``title``: type and help from the specs.

        Every flag defaults to None (not given), so that :meth:`from_args` passes on only the
        flags given and the class's defaults stay in one place.
        """
        group = parser.add_argument_group(title)
        for s in cls.specs().values():
            if s.kind == "bool":
                group.add_argument(s.flag, dest=s.name, action=argparse.BooleanOptionalAction, default=None,
                                   help=s.help_text())
            elif s.kind == "indices":
                group.add_argument(s.flag, dest=s.name, type=_int_list(s.flag), default=None, metavar="K0,K1,...",
                                   help=s.help_text())
            else:
                group.add_argument(s.flag, dest=s.name, type=int if s.kind == "int" else float, default=None,
                                   help=s.help_text())

    @classmethod
    def from_args(cls, args: argparse.Namespace):
        """The parameters from parsed flags (:meth:`add_arguments`; those not given keep their defaults).

        Raises
        ------
        ValueError
            Naming the flag, its value and the allowed range (``"--iso 1.0: allowed ..."``).
        """
        return cls(**{name: s.check_flag(getattr(args, name)) for name, s in cls.specs().items()
                      if getattr(args, name, None) is not None})

    def replace(self, **changes):
        """A copy with some fields changed, checked like :meth:`from_mapping`."""
        return type(self).from_mapping({**self.as_dict(), **changes}, where=type(self).__name__)

    def as_dict(self) -> dict:
        """Field name -> value."""
        return {name: getattr(self, name) for name in self.specs()}


def _int_list(flag: str):
    def parse(text: str):
        try:
            return tuple(int(t) for t in text.split(",") if t.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} takes comma-separated integers, got {text!r}") from None
    return parse
