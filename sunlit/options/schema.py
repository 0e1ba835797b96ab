"""The option schema: every option of every command written once, as an
:class:`Option` (its name, kind, default, help, flag, check and the methods
that read it), and what is generated from it:

- the request dataclasses (:class:`OptionGroup` subclasses: their fields,
  defaults and checks, each value checked where it enters the library);
- the command line's argparse arguments and argument groups
  (:func:`add_arguments`) and the values read back from them (:func:`values_from_args`);
- the command line of a request (:func:`argv_of`: the studio shows it and a
  test parses it back to the same request);
- the facade's keyword arguments and their docstrings (:func:`describe`).

This module imports no numpy (``import sunlit`` stays light); the checks
import what they need when they run.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from sunlit.errors import ParameterError
from sunlit.validate import MAX_MAGNITUDE, check_choice, check_lines, check_number, check_numbers, check_path

#: Kinds of value: how flag text is parsed and a value written back as text.
KINDS = ("text", "int", "float", "bool", "path", "numbers", "lines", "refs", "names", "any", "group")


@dataclass(frozen=True)
class Option:
    """One option, defined once.

    ``name`` is the request's field (``req.render.samples``) and, unless
    ``keyword`` says otherwise, the Python keyword (``sunlit.insert(samples=16)``);
    ``flag`` the command-line spelling (default ``--name-with-dashes``; ``""``:
    Python only). ``group`` is the option group holding it in an insertion
    (placement, render, estimation, photo, outdoor; material: composed into
    ``placement.material``; None: the request itself). ``methods``: the
    insertion methods that read it (None: every one); another method refuses it.
    ``check(label, value) -> value`` raises :class:`~sunlit.errors.ParameterError`
    naming the flag; ``choices`` are checked without one (a dict maps the
    command line's words to values). A ``path`` is first checked to be a name
    the native libraries can open (:func:`sunlit.validate.check_path`);
    ``output`` marks a path the command writes (a file or a folder), which the
    request keeps apart from its input paths (:meth:`OptionGroup.check_outputs`)."""

    name: str
    help: str = ""
    default: Any = None
    kind: str = "text"
    group: str | None = None
    flag: str | None = None
    aliases: tuple = ()
    positional: bool = False
    metavar: str | None = None
    choices: tuple | dict | None = None
    count: int | None = None          # numbers: how many; lines: how many (None: any)
    what: str = ""                    # numbers: what they are ("COL,ROW")
    check: Callable | None = None
    required: bool = False
    methods: tuple | None = None
    keyword: str | None = None
    type: str = "object"              # the field's annotation
    factory: Callable | None = None   # a default made per request (nested option groups)
    exclusive: str | None = None      # command line: one of the options with this key
    section: str | None = None        # command line: the argument group (default: the group's)
    output: bool = False              # path: written by the command (never one of its inputs)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"option {self.name}: unknown kind {self.kind!r}")

    @property
    def cli(self) -> str | None:
        """The command line's flag (None: Python only; positionals: their name)."""
        if self.positional:
            return self.name
        if self.flag == "":
            return None
        return self.flag or "--" + self.name.replace("_", "-")

    @property
    def label(self) -> str:
        """What messages call it: the flag, else the name."""
        return self.cli if self.cli and not self.positional else self.name

    @property
    def key(self) -> str:
        """The Python keyword."""
        return self.keyword or self.name

    def but(self, **changes) -> Option:
        """This option with some attributes changed (another command's default or help)."""
        return dataclasses.replace(self, **changes)

    def applies_to(self, method: str) -> bool:
        return self.methods is None or method in self.methods

    def validate(self, value, label: str | None = None):
        """The value checked and normalised (None passes where it is the default)."""
        label = label or self.label
        if value is None and self.default is None and not self.required:
            return None
        if self.kind == "path" and (self.check is None or isinstance(value, (str, bytes, os.PathLike))):
            value = check_path(label, value)
        if self.check is not None:
            return self.check(label, value)
        if self.choices is not None:
            return check_choice(label, value, tuple(self.values()))
        return value

    def values(self):
        """The values ``choices`` allows."""
        return self.choices.values() if isinstance(self.choices, dict) else self.choices

    # -- text (command line) ------------------------------------------------

    def parse(self, text):
        """Flag text -> value (the command line's reading; None stays None)."""
        if text is None or self.kind in ("bool", "group", "any"):
            return text
        if isinstance(self.choices, dict):
            return self.choices.get(text, text)
        if self.kind == "int":
            return int(text)
        if self.kind == "float":
            return float(text)
        if self.kind == "path":
            return Path(text)
        if self.kind == "numbers":
            return parse_numbers(text, self.count, self.what)
        if self.kind == "lines":
            return parse_lines(text, self.label, self.count)
        if self.kind == "refs":
            return parse_refs(text, self.label)
        if self.kind == "names":
            return tuple(v.strip() for v in str(text).split(",") if v.strip())
        return text

    def format(self, value) -> str:
        """A value as flag text that :meth:`parse` reads back to the same value."""
        if isinstance(self.choices, dict):
            return next(k for k, v in self.choices.items() if v == value)
        if self.kind == "float":
            return number_text(value)
        if self.kind == "int":
            return str(int(value))
        if self.kind == "numbers":
            return ",".join(number_text(v) for v in value)
        if self.kind in ("lines", "refs"):
            return ";".join(",".join(number_text(v) for v in _flat(p)) for p in value)
        if self.kind == "names":
            return ",".join(value)
        if isinstance(value, (tuple, list)) and all(isinstance(v, (int, float)) for v in value):
            return ",".join(number_text(v) for v in value)        # E|R,G,B (--sun-irradiance) as typed
        return str(value)


def _flat(x):
    import numpy as np
    return np.ravel(np.asarray(x, np.float64)).tolist()


def number_text(x) -> str:
    """A number as the command line writes it (9 significant digits)."""
    return f"{float(x):.9g}"


def same_value(a, b) -> bool:
    """Whether two option values are the same (numbers, tuples, arrays, paths)."""
    if a is None or b is None:
        return a is b
    try:
        return bool(a == b)
    except ValueError:                  # arrays: compared by their numbers
        pass
    try:
        return _flat(a) == _flat(b)
    except (TypeError, ValueError):
        return False


# ---------------------------------------------------------------------------
# Checks (each names the flag)
# ---------------------------------------------------------------------------


def number(lo=None, hi=None, *, integer: bool = False, lo_open: bool = False, hi_open: bool = False):
    """A finite number within the bounds (:func:`sunlit.validate.check_number`)."""
    def check(label, value):
        return check_number(label, value, lo, hi, integer=integer, lo_open=lo_open, hi_open=hi_open)
    return check


def numbers(n: int, what: str, limit: float = MAX_MAGNITUDE):
    """``n`` finite numbers within ``-limit .. limit`` (:func:`sunlit.validate.check_numbers`)."""
    def check(label, value):
        return check_numbers(label, value, n, what, limit)
    return check


def direction(label, value) -> tuple:
    """Three numbers, not all zero, as a unit vector."""
    from sunlit.geometry.directions import unit_vector
    return tuple(unit_vector(check_numbers(label, value, 3, "X,Y,Z", MAX_MAGNITUDE), label))


def lines(count: int | None = None):
    """Pixel line segments (:func:`sunlit.validate.check_lines`)."""
    def check(label, value):
        return check_lines(label, value, count)
    return check


def choice_lower(choices):
    """One of ``choices``, in any case."""
    def check(label, value):
        return check_choice(label, str(value).lower(), choices)
    return check


# ---------------------------------------------------------------------------
# Flag text
# ---------------------------------------------------------------------------


def parse_numbers(text, n: int, what: str) -> tuple:
    """``n`` comma-separated numbers (argparse's type: its error names the flag)."""
    try:
        vals = tuple(float(x) for x in str(text).replace(" ", "").split(","))
    except ValueError:
        vals = ()
    if len(vals) != n:
        raise argparse.ArgumentTypeError(f"must be {what} ({n} comma-separated numbers), got {text!r}")
    return vals


def parse_lines(text, flag: str, count: int | None = None) -> tuple:
    """``x1,y1,x2,y2;x3,y3,x4,y4;...`` -> a tuple of (2, 2) arrays."""
    import numpy as np
    try:
        parts = [[float(v) for v in p.split(",")] for p in str(text).strip().strip(";").split(";")]
    except ValueError:
        parts = []
    if not parts or any(len(p) != 4 for p in parts):
        parts = []                                  # check_lines gives the message
    return check_lines(f"{flag} {text!r}", [np.asarray(p) for p in parts], count)


def parse_refs(text, flag: str) -> tuple:
    """``fx,fy,tx,ty,m;...`` -> a tuple of number tuples (checked by the option group)."""
    parts = []
    for p in str(text).strip().strip(";").split(";"):
        try:
            parts.append(tuple(float(v) for v in p.split(",")))
        except ValueError:
            raise ParameterError(f"{flag} {text!r}: give FOOT_X,FOOT_Y,TOP_X,TOP_Y,METRES per "
                                 "reference, separated by ';'") from None
    return tuple(parts)


# ---------------------------------------------------------------------------
# Request dataclasses
# ---------------------------------------------------------------------------


class OptionGroup:
    """Base of the request dataclasses: ``class RenderOptions(OptionGroup,
    options=RENDER)`` makes a dataclass whose fields are the options (in
    order), with their defaults; ``__post_init__`` checks each value
    (:meth:`Option.validate`), then :meth:`validate` checks them together."""

    OPTIONS: ClassVar[tuple] = ()

    def __init_subclass__(cls, options=None, **kwargs):
        super().__init_subclass__(**kwargs)
        if options is None:
            return
        cls.OPTIONS = tuple(options)
        annotations = {}
        for o in cls.OPTIONS:
            annotations[o.name] = o.type
            meta = {"option": o}
            if o.factory is not None:
                setattr(cls, o.name, dataclasses.field(default_factory=o.factory, metadata=meta))
            elif o.required:
                setattr(cls, o.name, dataclasses.field(metadata=meta))
            else:
                setattr(cls, o.name, dataclasses.field(default=o.default, metadata=meta))
        cls.__annotations__ = annotations
        dataclass(cls)

    def __post_init__(self):
        for o in self.OPTIONS:
            if o.kind != "group":
                setattr(self, o.name, o.validate(getattr(self, o.name), self.label(o)))
        self.validate()
        self.check_outputs()

    def label(self, option: Option) -> str:
        """What messages call ``option`` (its flag)."""
        return option.label

    def validate(self) -> None:
        """Checks of several values together (subclasses)."""

    def paths(self, output: bool) -> list[tuple[str, Path]]:
        """The (flag, path) of every path option given, the nested groups' included: the
        outputs (``output``) or the inputs."""
        out = []
        for o in self.OPTIONS:
            v = getattr(self, o.name)
            if o.kind == "group" and isinstance(v, OptionGroup):
                out += v.paths(output)
            elif o.kind == "path" and isinstance(v, Path) and o.output == output:
                out.append((self.label(o), v))
        return out

    def check_outputs(self) -> None:
        """No output is an input, inside an input folder or holding an input, nor another
        output (:func:`sunlit.io.outputs.check_apart`: links followed), when the request is
        made - before any work."""
        outputs = self.paths(output=True)
        if outputs:
            from sunlit.io.outputs import check_apart
            check_apart(outputs, self.paths(output=False))

    @classmethod
    def option(cls, name: str) -> Option:
        return next(o for o in cls.OPTIONS if o.name == name)

    @classmethod
    def of(cls, **kwargs):
        """The request of keyword arguments (the options' keywords: ``scene`` for
        ``scene_dir``...); an unknown keyword is refused naming the ones there are."""
        by_key = {o.key: o for o in cls.OPTIONS if o.kind != "group"}
        fields = {}
        for k, v in kwargs.items():
            o = by_key.get(k)
            if o is None:
                raise ParameterError(f"unknown option {k!r}; the options are {', '.join(by_key)}")
            fields[o.name] = v
        missing = [o.key for o in cls.OPTIONS if o.required and o.name not in fields]
        if missing:
            raise ParameterError(f"give {', '.join(missing)}")
        return cls(**fields)


def options_by_key(options) -> dict:
    """Keyword -> the options with that keyword (an insertion has two ``sun_lines``)."""
    out: dict = {}
    for o in options:
        out.setdefault(o.key, []).append(o)
    return out


# ---------------------------------------------------------------------------
# The command line, generated
# ---------------------------------------------------------------------------


class ArgumentParser(argparse.ArgumentParser):
    """argparse reading negative comma-separated values (``--at -1,5``,
    ``--sun-dir -0.3,-1,0``) as values, not as options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?\.?\d[\d.eE+-]*)*$")


class _StrictParser(ArgumentParser):
    def error(self, message):
        raise ParameterError(message)


def parse_argv(options, argv, sections=None) -> dict:
    """The values (by keyword) the command line reads from ``argv``, with a parser
    generated from ``options`` as the command line's is."""
    parser = _StrictParser(add_help=False)
    add_arguments(parser, options, sections)
    return values_from_args(parser.parse_args(argv), options)


class HelpFormatter(argparse.HelpFormatter):
    """Help that shows an option's default where it has one (not "None", not
    on/off switches, not where the help already says it)."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        said = re.search(r"\(default|;\s*default|default:", text)          # the help says it already
        if (d is None or d is argparse.SUPPRESS or isinstance(d, bool) or said
                or not (action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE))):
            return text
        return text + " (default: %(default)s)"


def add_arguments(parser, options, sections: dict | None = None, required_exclusive=()) -> None:
    """The argparse arguments of ``options`` on ``parser``, in order: each
    option in the argument group ``sections[option.section or option.group]``
    (None: the parser's own options), options sharing a flag merged into one
    argument (their helps joined), options sharing ``exclusive`` made mutually
    exclusive (required when the key is in ``required_exclusive``). When the
    options hold a ``--method`` choice, an option only some of those methods
    read says which (unless its argument group's title does)."""
    sections = sections or {}
    method = next((o for o in options if o.cli == "--method" and o.choices), None)
    groups, exclusive, seen = {}, {}, {}
    merged = {}
    for o in options:
        if o.cli is not None:
            merged.setdefault(o.cli, []).append(o)
    for o in options:
        if o.cli is None or o.cli in seen:
            continue
        seen[o.cli] = o
        title = sections.get(o.section or o.group)
        if title is None:
            target = parser
        else:
            if title not in groups:
                groups[title] = parser.add_argument_group(title)
            target = groups[title]
        if o.exclusive is not None:
            if o.exclusive not in exclusive:
                exclusive[o.exclusive] = target.add_mutually_exclusive_group(
                    required=o.exclusive in required_exclusive)
            target = exclusive[o.exclusive]
        helps = [x.help for x in merged[o.cli] if x.help]
        if method is not None and not (title and "--method" in title):
            only = [m for m in method.values() if any(x.applies_to(m) for x in merged[o.cli])]
            if len(only) < len(tuple(method.values())):
                helps.append(f"[--method {' / '.join(only)} only]")
        target.add_argument(*_names(o), **_argparse_kwargs(o, " ".join(helps)))


def _names(o: Option) -> tuple:
    if o.positional:
        return (o.name,)
    return (*[a for a in o.aliases if len(a) == 2], o.cli, *[a for a in o.aliases if len(a) > 2])


def _argparse_kwargs(o: Option, help_text: str) -> dict:
    kw: dict = {"help": help_text}
    if o.positional:
        if not o.required:
            kw["nargs"] = "?"
    else:
        kw["dest"] = o.name
        if o.required:
            kw["required"] = True
    if o.metavar is not None:
        kw["metavar"] = o.metavar
    if o.kind == "bool":
        kw["action"] = "store_false" if o.default else "store_true"
        kw["default"] = bool(o.default)
        return kw
    if isinstance(o.choices, dict):
        kw["choices"] = list(o.choices)
        kw["default"] = next((k for k, v in o.choices.items() if v == o.default), None)
    elif o.choices is not None:
        kw["choices"] = list(o.choices)
        kw["default"] = o.default
    else:
        kw["default"] = o.default
    if o.kind in ("int", "float", "path", "numbers"):
        kw["type"] = {"int": int, "float": float, "path": Path}.get(o.kind) or _numbers_type(o)
    return kw


def _numbers_type(o: Option):
    def parse(text):
        return parse_numbers(text, o.count, o.what)
    parse.__name__ = "numbers"
    return parse


def values_from_args(args, options) -> dict:
    """The options' values (by keyword) from parsed flags: the text kinds
    parsed (lines, references, names), the switches and choice words turned
    into values. Options the command has no flag for are left out; of options
    sharing a flag, the one the parsed ``--method`` reads parses it."""
    a = vars(args)
    out = {}
    for key, same in options_by_key(o for o in options if o.cli is not None and o.name in a).items():
        o = next((x for x in same if "method" in a and x.applies_to(a["method"])), same[0])
        v = a[o.name]
        if o.kind in ("lines", "refs", "names") or isinstance(o.choices, dict):
            v = o.parse(v)
        out[key] = v
    return out


def argv_of(options, values: dict) -> list:
    """The flags that give ``values`` (by keyword): positionals first, then each
    option whose value is not its default, in the options' order."""
    head, tail = [], []
    for o in options:
        if o.key not in values or o.cli is None:
            continue
        v = values[o.key]
        if v is None or (not o.required and same_value(v, o.default)):
            continue
        flag = next((a for a in o.aliases if len(a) == 2), o.cli)      # the short spelling: -o
        if o.positional:
            head.append(str(v))
        elif o.kind == "bool":
            tail.append(flag)
        else:
            tail += [flag, o.format(v)]
    return head + tail


def describe(options, skip=(), methods=()) -> str:
    """The options as the rows of a NumPy docstring section (the facade's keyword
    arguments): keyword, kind or choices, default, flag, help, and which of ``methods``
    read it when not all do."""
    import textwrap
    rows, seen = [], {}
    for o in options:
        if o.key in skip or o.kind == "group":
            continue
        if o.key in seen:                 # one keyword, one meaning per method (sun_lines)
            seen[o.key].append(o)
            continue
        seen[o.key] = [o]
    for key, same in seen.items():
        o = same[0]
        kind = "{" + ", ".join(repr(v) for v in o.values()) + "}" if o.choices is not None else o.kind
        default = "required" if o.required else f"default {o.default!r}"
        flag = f"; ``{o.cli}``" if o.cli and not o.positional else ""
        used = [m for m in methods if any(x.applies_to(m) for x in same)]
        only = f" (method {' / '.join(used)} only)" if len(used) < len(methods) else ""
        text = " ".join(x.help or x.name for x in same) + only
        rows.append(f"{key} : {kind}, {default}{flag}\n" + textwrap.fill(text, 96, initial_indent="    ",
                                                                          subsequent_indent="    "))
    return "\n".join(rows)


__all__ = ["ArgumentParser", "HelpFormatter", "Option", "OptionGroup", "add_arguments", "argv_of", "choice_lower",
           "describe", "direction", "lines", "number", "number_text", "numbers", "options_by_key", "parse_argv",
           "parse_lines", "parse_numbers", "parse_refs", "same_value", "values_from_args"]
