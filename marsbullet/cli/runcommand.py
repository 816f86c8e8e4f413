"""Command-line flags generated from a run command's ``Params`` model.

One source of flags, defaults, help text and validation: every field of ``Params`` becomes a
``--kebab-case`` flag whose help is the field's ``description`` (plus its default), and the
values given are validated by ``Params`` itself, so a sweep file, a test and the CLI accept
exactly the same inputs. Errors name the flag the user typed (``--cell-size``), never a field or
an internal name.

Value syntax (also shown in every run command's ``--help``):

* numbers and words as usual; bools as ``--x`` / ``--no-x``; a bool that may also be a word
  (``bool | Literal[...]``) as ``--x``, ``--x WORD`` or ``--no-x``;
* ``none`` for an optional field (``X | None``) sets it to None, e.g. ``--long-range none``;
* tuples: ``A,B,...`` (``--hazard-costs 1,2,4,8``), sizes also ``WxH`` (``--size 48x48``);
* lists of tuples: ``X,Y;X,Y`` (``--waypoints "14,10;14,13"``);
* nested models: ``key=value,key=value`` (``--devil x=16,y=10.5``), lists of them separated
  by ``;``;
* any list or nested value may instead be given as JSON (``--devil '{"x": 16, "y": 10.5}'``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import textwrap
import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from marsbullet.cli.outputs import add_video_arguments, check_outputs, traced_run
from marsbullet.core.config import check_depth, validate
from marsbullet.core.errors import EXIT_PARTIAL, InputError
from marsbullet.core.stdio import check_stdout
from marsbullet.runs import check_seed, dumps, get_command

SYNTAX = """\
value syntax:
  bools        --x / --no-x
  optional     none  (sets an optional value to none: unlimited / default)
  tuples       A,B,...   sizes also WxH, e.g. --size 48x48
  lists        X,Y;X,Y   e.g. --waypoints "14,10;14,13"
  nested       key=value,key=value   lists of them separated by ';'
  any list or nested value may also be given as JSON, e.g. '[[14,10],[14,13]]'
"""

NONE_WORDS = ("none", "null")


def flag_of(name: str) -> str:
    """``connection_time`` -> ``--connection-time``."""
    return "--" + name.replace("_", "-")


# -- parsing one value ---------------------------------------------------------------------------


def _unwrap_optional(annotation: Any) -> tuple[Any, bool]:
    if get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        if len(args) < len(get_args(annotation)) and len(args) == 1:
            return args[0], True
    return annotation, False


def _bool_words(tp: Any) -> tuple[str, ...]:
    """The words of a ``bool | Literal["word", ...]`` field (``radio_line_of_sight``: true,
    false or "data"), or () for any other type."""
    if get_origin(tp) not in (Union, types.UnionType) or bool not in get_args(tp):
        return ()
    words: list[str] = []
    for arg in get_args(tp):
        if arg is bool:
            continue
        if get_origin(arg) is not Literal or not all(isinstance(w, str) for w in get_args(arg)):
            return ()
        words += get_args(arg)
    return tuple(words)


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _scalar(tp: Any, text: str) -> Any:
    text = text.strip()
    if tp is int:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"expected an integer, got {text!r}") from None
    if tp is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {text!r}") from None
    if tp is bool:
        low = text.lower()
        if low in ("true", "yes", "1"):
            return True
        if low in ("false", "no", "0"):
            return False
        raise ValueError(f"expected true or false, got {text!r}")
    return text


def _tuple_items(tp: Any) -> list[Any] | None:
    """Element types of a fixed tuple, ``[t, ...]`` for ``tuple[t, ...]``; None if not a tuple."""
    if get_origin(tp) is not tuple:
        return None
    return list(get_args(tp))


def _parse_tuple(tp: Any, text: str) -> tuple:
    items = _tuple_items(tp) or []
    if "," in text:
        parts = text.split(",")
    elif "x" in text.lower():
        parts = text.lower().split("x")
    else:
        parts = [text]
    if len(items) == 2 and items[1] is Ellipsis:
        return tuple(_scalar(items[0], p) for p in parts if p.strip())
    if len(parts) != len(items):
        raise ValueError(f"expected {len(items)} values separated by ',', got {text!r}")
    return tuple(_scalar(t, p) for t, p in zip(items, parts, strict=True))


def _parse_keyvalues(text: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"expected key=value, got {part!r}")
        try:
            out[key.strip()] = _json(value)
        except ValueError:
            out[key.strip()] = value.strip()
    return out


def _json(text: str) -> Any:
    """JSON text, its nesting bounded before it is parsed (no RecursionError)."""
    try:
        check_depth(text, "value")
    except InputError as exc:
        raise ValueError(exc.message) from None
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"not valid JSON: {exc}") from None


def parse_value(annotation: Any, text: str) -> Any:
    """A command-line string as the Python value of a field typed ``annotation``.

    Only the syntax is checked here (ValueError); ranges and choices are ``Params``' job.
    """
    tp, optional = _unwrap_optional(annotation)
    stripped = text.strip()
    if optional and stripped.lower() in NONE_WORDS and tp is not str:
        return None
    words = _bool_words(tp)
    if words:
        if stripped in words:
            return stripped
        try:
            return _scalar(bool, stripped)
        except ValueError:
            accepted = ", ".join(("true", "false", *words))
            raise ValueError(f"expected one of {accepted}, got {stripped!r}") from None
    origin = get_origin(tp)
    structured = origin in (list, tuple, dict) or _is_model(tp)
    if structured and stripped[:1] in ("[", "{"):
        return _json(stripped)
    if _is_model(tp) or origin is dict:
        return _parse_keyvalues(stripped)
    if origin is tuple:
        return _parse_tuple(tp, stripped)
    if origin is list:
        (item,) = get_args(tp) or (str,)
        parts = [p for p in stripped.split(";") if p.strip()]
        return [parse_value(item, p) for p in parts]
    if origin is Literal:
        return stripped
    if origin is not None or structured:
        return _json(stripped)
    return _scalar(tp, stripped)


# -- help text -----------------------------------------------------------------------------------


def _extra(info: FieldInfo) -> dict[str, Any]:
    return info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}


def _metavar(name: str, info: FieldInfo) -> str | None:
    if "metavar" in _extra(info):
        return str(_extra(info)["metavar"])
    tp, _ = _unwrap_optional(info.annotation)
    origin = get_origin(tp)
    if origin is Literal:
        return "{" + ",".join(str(a) for a in get_args(tp)) + "}"
    if _bool_words(tp):
        return "{" + ",".join(("true", "false", *_bool_words(tp))) + "}"
    if tp is int:
        return "N"
    if tp is float:
        return "X"
    if tp is str:
        return name.upper()
    if _is_model(tp):
        return "KEY=VALUE,..."
    if origin is tuple:
        items = _tuple_items(tp) or []
        return "A,B,..." if Ellipsis in items else ",".join("ABCDEFGH"[: len(items)])
    if origin is list:
        (item,) = get_args(tp) or (str,)
        item, _ = _unwrap_optional(item)
        if _is_model(item):
            return "KEY=VALUE,...;..."
        if get_origin(item) is tuple:
            return "X,Y;X,Y"
        return "A;B;..."
    return "JSON"


def _show(value: Any, metavar: str | None) -> str:
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    if isinstance(value, tuple) and metavar and "x" in metavar.lower() and len(value) == 2:
        return f"{value[0]}x{value[1]}"
    if isinstance(value, tuple):
        return ",".join(_show(v, None) for v in value)
    if isinstance(value, list):
        return ";".join(_show(v, None) for v in value) if value else "empty"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return dumps(value)
    return str(value)


def _help(name: str, info: FieldInfo, metavar: str | None) -> str:
    text = (info.description or "").rstrip(".")
    if info.default_factory is not None:
        default = info.default_factory()  # type: ignore[call-arg]
    else:
        default = info.default
    if default is None:
        return text or "(default: none)"
    if isinstance(default, bool):
        shown = flag_of(name) if default else "--no-" + flag_of(name)[2:]
    else:
        shown = _show(default, metavar)
    return f"{text} (default {shown})" if text else f"(default {shown})"


# -- argparse plumbing ---------------------------------------------------------------------------


def _values(namespace: argparse.Namespace) -> tuple[dict[str, Any], dict[str, str]]:
    if not hasattr(namespace, "_params"):
        namespace._params, namespace._flags = {}, {}
    return namespace._params, namespace._flags


class _Field(argparse.Action):
    """Parse the flag's text for one ``Params`` field into ``namespace._params``."""

    def __init__(self, *args: Any, field_name: str, annotation: Any, **kwargs: Any) -> None:
        self.field_name, self.annotation = field_name, annotation
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        params, flags = _values(namespace)
        try:
            params[self.field_name] = parse_value(self.annotation, values)
        except ValueError as exc:
            raise InputError(option_string or flag_of(self.field_name), str(exc)) from None
        flags[self.field_name] = option_string or flag_of(self.field_name)


class _Bool(argparse.Action):
    def __init__(self, *args: Any, field_name: str, **kwargs: Any) -> None:
        self.field_name = field_name
        super().__init__(*args, nargs=0, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        params, flags = _values(namespace)
        params[self.field_name] = not (option_string or "").startswith("--no-")
        flags[self.field_name] = flag_of(self.field_name)


@dataclass(frozen=True)
class Alias:
    """An extra, older spelling that appends one item to a list field, e.g. ``--start X,Y``
    for ``starts`` or ``--devil-at X Y`` for ``devil_list``."""

    flag: str
    field: str
    help: str
    metavar: str | tuple[str, ...]
    nargs: int | None = None
    item: Callable[[list[str] | str], Any] = field(default=lambda v: v)


class _Append(argparse.Action):
    def __init__(self, *args: Any, alias: Alias, **kwargs: Any) -> None:
        self.alias = alias
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        params, flags = _values(namespace)
        try:
            item = self.alias.item(values)
        except ValueError as exc:
            raise InputError(option_string or self.alias.flag, str(exc)) from None
        if flags.get(self.alias.field) != self.alias.flag:
            params[self.alias.field] = []  # the first --start replaces the default list
        params[self.alias.field].append(item)
        flags[self.alias.field] = self.alias.flag


def _seed(text: str) -> int:
    try:
        return check_seed(int(text))
    except (ValueError, InputError):
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None


def add_params_arguments(
    parser: argparse.ArgumentParser, model: type[BaseModel], aliases: Sequence[Alias] = ()
) -> None:
    """A flag for every field of ``model`` (help from its description), the aliases, and the
    flags every run command takes (``--seed``, ``--json``)."""
    group = parser.add_argument_group("parameters")
    for name, info in model.model_fields.items():
        metavar = _metavar(name, info)
        help_text = _help(name, info, metavar)
        tp, _ = _unwrap_optional(info.annotation)
        flag = flag_of(name)
        if tp is bool:
            group.add_argument(
                flag, "--no-" + flag[2:], action=_Bool, field_name=name, help=help_text
            )
        elif _bool_words(tp):  # --x (true), --x WORD, --no-x (false)
            group.add_argument(
                flag,
                nargs="?",
                const="true",
                action=_Field,
                field_name=name,
                annotation=info.annotation,
                metavar=metavar,
                help=help_text,
            )
            group.add_argument("--no-" + flag[2:], action=_Bool, field_name=name, help="= false")
        else:
            group.add_argument(
                flag,
                action=_Field,
                field_name=name,
                annotation=info.annotation,
                metavar=metavar,
                help=help_text,
            )
    for alias in aliases:
        group.add_argument(
            alias.flag,
            action=_Append,
            alias=alias,
            nargs=alias.nargs,
            metavar=alias.metavar,
            help=alias.help,
        )
    run = parser.add_argument_group("run")
    run.add_argument(
        "--seed", type=_seed, default=0, metavar="S", help="run seed, a non-negative integer (0)"
    )
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_video_arguments(run)


# -- from a namespace to a run -------------------------------------------------------------------


def as_flag(
    exc: InputError,
    model: type[BaseModel],
    flags: dict[str, str] | None = None,
    internal: dict[str, str] | None = None,
) -> InputError:
    """The same error, naming the flag (``--connection-time``) instead of the field.

    ``flags`` maps fields to the flag the user typed (an alias such as ``--start``);
    ``internal`` maps names raised by inner code (``vertex_spacing``) to the field they come from.
    """
    if exc.field.startswith("-"):
        return exc
    root, _, rest = exc.field.partition(".")
    root = (internal or {}).get(root, root)
    if root not in model.model_fields:
        return exc
    flag = (flags or {}).get(root, flag_of(root))
    where = "".join(f"[{p}]" if p.isdigit() else f".{p}" for p in rest.split(".")) if rest else ""
    return InputError(flag, f"{where.lstrip('.')}: {exc.message}" if where else exc.message)


def only_with_errors(model: type[BaseModel], params: BaseModel, given: dict[str, str]) -> None:
    """Flags that only apply with another setting (``json_schema_extra={"only_with": {...}}``)."""
    for name, flag in given.items():
        info = model.model_fields.get(name)
        if info is None:
            continue
        for other, value in _extra(info).get("only_with", {}).items():
            if getattr(params, other) != value:
                raise InputError(flag, f"only applies with {flag_of(other)} {value}")


def _input_files(params: BaseModel) -> list[tuple[str, str | None]]:
    """The files a run reads (``--map PATH``), which no output of it may replace."""
    value = getattr(params, "map", None)
    if isinstance(value, str) and os.path.isfile(value):
        return [("--map", value)]
    return []


@dataclass(frozen=True)
class RunCLI:
    """How one run command appears on the command line."""

    name: str
    help: str
    description: str
    aliases: tuple[Alias, ...] = ()
    internal: dict[str, str] = field(default_factory=dict)

    def register(self, sub: argparse._SubParsersAction, full: bool = True) -> None:
        """Add the subcommand; with ``full`` also its flags (importing the command's module)."""
        p = sub.add_parser(
            self.name,
            help=self.help,
            description=textwrap.fill(self.description, 80),
            epilog=SYNTAX,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        if full:
            add_params_arguments(p, get_command(self.name).model, self.aliases)
        p.set_defaults(handler=self.handle)

    def handle(self, args: argparse.Namespace) -> int:
        command = get_command(self.name)
        model = command.model
        given, flags = _values(args)
        try:
            params = validate(model, given)
            only_with_errors(model, params, flags)
            command.check(params)  # what the run checks before simulating (maps, --gui, ...)
            check_outputs(args, _input_files(params))
            check_stdout()  # a closed or full stdout would lose the record after the run
            done = traced_run(command.module.run, params, args.seed, args)
        except InputError as exc:  # also what the run finds later, e.g. a malformed map file
            raise as_flag(exc, model, flags, self.internal) from None
        record = done.record
        if args.json:
            sys.stdout.write(dumps(record) + "\n")
        else:
            sys.stdout.write(command.summary(record).rstrip() + "\n")
        sys.stdout.flush()
        for line in done.failures:  # the record is out; say what is missing, in one line each
            sys.stderr.write(f"marsbullet {self.name}: error: {line} (the run finished)\n")
        return EXIT_PARTIAL if done.failures else 0
