"""Griffe extension: the allocators' constructors with their options as keywords.

An allocator's options are class attributes (:class:`allocenvs.allocation.Option`), and
its constructor takes them as ``**options``; at run time each class carries the real
signature (``inspect.signature(WLS)`` lists ``gamma``, ``Wv``, ... with their defaults),
which static analysis cannot see.  For the documentation site this extension gives every
such class an ``__init__`` with that signature, so the page shows the options and the
docstring's *Parameters* match the signature (griffe warns on a documented parameter
the signature lacks, and strict mode fails on the warning).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

import griffe

KINDS = {
    inspect.Parameter.POSITIONAL_ONLY: griffe.ParameterKind.positional_only,
    inspect.Parameter.POSITIONAL_OR_KEYWORD: griffe.ParameterKind.positional_or_keyword,
    inspect.Parameter.VAR_POSITIONAL: griffe.ParameterKind.var_positional,
    inspect.Parameter.KEYWORD_ONLY: griffe.ParameterKind.keyword_only,
    inspect.Parameter.VAR_KEYWORD: griffe.ParameterKind.var_keyword,
}


def _text(annotation: Any) -> str | None:
    if annotation is inspect.Parameter.empty:
        return None
    return annotation if isinstance(annotation, str) else inspect.formatannotation(annotation)


def option_signature(obj: type) -> inspect.Signature | None:
    """The signature of a class with ``OPTIONS``, its ``**options`` spelled out; else None."""
    options = getattr(obj, "OPTIONS", None)
    if not options:
        return None
    sig = inspect.signature(obj)
    params = list(sig.parameters.values())
    if params and params[-1].kind is inspect.Parameter.VAR_KEYWORD:
        params = params[:-1] + [
            inspect.Parameter(
                o.name, inspect.Parameter.KEYWORD_ONLY, default=o.default, annotation=o.annotation
            )
            for o in options
        ]
    return sig.replace(parameters=params)


class OptionSignatures(griffe.Extension):
    """Give the classes with ``OPTIONS`` under ``allocenvs.allocation`` their signatures."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        if pkg.name != "allocenvs":
            return
        allocation = pkg["allocation"]
        for mod_name, module in allocation.modules.items():
            if mod_name.startswith("_"):
                continue
            runtime = importlib.import_module(module.path)
            for name, cls in module.classes.items():
                obj = getattr(runtime, name, None)
                if cls.is_alias or not isinstance(obj, type):
                    continue  # imported here, documented where it is defined
                self._replace(cls, obj, own="__init__" in cls.members)

    @staticmethod
    def _replace(cls: griffe.Class, obj: type, *, own: bool) -> None:
        sig = option_signature(obj)
        if sig is None:
            return
        params = griffe.Parameters(
            griffe.Parameter("self", kind=griffe.ParameterKind.positional_or_keyword),
            *(
                griffe.Parameter(
                    p.name,
                    annotation=_text(p.annotation),
                    kind=KINDS[p.kind],
                    default=None if p.default is inspect.Parameter.empty else repr(p.default),
                )
                for p in sig.parameters.values()
            ),
        )
        if own:
            cls.members["__init__"].parameters = params
            return
        init = griffe.Function(
            "__init__", parameters=params, returns="None", lineno=cls.lineno, endlineno=None
        )
        cls.set_member("__init__", init)
