"""python3 -m wmrlab.serve_controller MODULE:CLASS [--url ws://.../ws/runs/ID/control] [--token T]

Serves one run with a wmrlab.Controller subclass. Without --url it speaks the protocol on
stdin/stdout (how `wmrlab run scenario.json --controller-cmd "..."` and
`wmrlab serve --allow-controller-command NAME="..."` start it); with --url it connects to a
run started on the server whose controller has no `command`. MODULE is imported by name (the
current directory and --path are searched first) or given as a file path (my_law.py:MyLaw).
--set name=value changes a parameter's default (the scenario's overrides still win).
Exit status: 0 when the run ended finished or stopped, 1 otherwise (2: bad arguments).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
import traceback
from pathlib import Path
from typing import List, Optional, Type

from .controller import Controller, Parameter
from .controller_links import StdioLink, WebSocketLink
from .controller_protocol import ProtocolError, serve
from .errors import ConnectionFailed

#: Run statuses after which the controller did its job.
GOOD_ENDINGS = ("finished", "stopped")


def load_controller(spec: str, search: Optional[List[str]] = None) -> Type[Controller]:
    """The class named by "module:Class" or "path/to/file.py:Class"."""
    module_name, sep, class_name = spec.rpartition(":")
    if not sep or not module_name or not class_name:
        raise ValueError(f"{spec!r}: give MODULE:CLASS, e.g. my_law:MyLaw or examples/my_law.py:MyLaw")
    for folder in reversed([os.getcwd()] + list(search or [])):
        if folder not in sys.path:
            sys.path.insert(0, folder)
    if module_name.endswith(".py") or os.sep in module_name:
        path = Path(module_name).resolve()
        if not path.is_file():
            raise ValueError(f"{spec!r}: no file {path}")
        module_spec = importlib.util.spec_from_file_location(path.stem, path)
        assert module_spec is not None and module_spec.loader is not None
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[path.stem] = module
        module_spec.loader.exec_module(module)
    else:
        module = importlib.import_module(module_name)
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ValueError(f"{spec!r}: {module_name}.{class_name} is not a wmrlab.Controller subclass")
    return cls


def with_defaults(cls: Type[Controller], settings: List[str]) -> Type[Controller]:
    """A subclass whose declared defaults are changed by --set name=value."""
    if not settings:
        return cls
    declared = {p.name: p for p in cls.parameters}
    changed = dict(declared)
    for item in settings:
        name, sep, value = item.partition("=")
        if not sep or name not in declared:
            raise ValueError(f"--set {item!r}: give name=value for a declared parameter ({', '.join(declared) or 'none'})")
        old = declared[name]
        changed[name] = Parameter(old.name, float(value), old.min, old.max, old.unit, old.tunable, old.description)
    return type(cls.__name__, (cls,), {"parameters": [changed[p.name] for p in cls.parameters]})


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m wmrlab.serve_controller",
                                     description="serve one wmrlab run with a Python controller "
                                                 "(docs/external-controllers.md)")
    parser.add_argument("controller", help="MODULE:CLASS, a wmrlab.Controller subclass")
    parser.add_argument("--url", default=None,
                        help="ws://HOST:PORT/ws/runs/ID/control (default: stdio, for --controller-cmd)")
    parser.add_argument("--token", default=os.environ.get("WMRLAB_TOKEN"),
                        help="the server's --token (default $WMRLAB_TOKEN)")
    parser.add_argument("--path", action="append", default=[], help="a folder to import MODULE from (repeatable)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="change a declared parameter's default (repeatable)")
    args = parser.parse_args(argv)
    # stdio: claim fd 1 before the law's module is imported, so nothing it prints reaches the protocol.
    link = None if args.url else StdioLink(claim_stdout=True)
    try:
        cls = with_defaults(load_controller(args.controller, args.path), args.set)
        controller = cls()
        controller.hello()  # a bad declaration fails here, in the terminal
    except (ValueError, ImportError, TypeError) as error:
        print(f"wmrlab.serve_controller: {error}", file=sys.stderr)
        return 2
    try:
        if link is None:
            link = WebSocketLink(args.url, args.token)
        ending = serve(controller, link)
    except (ConnectionFailed, ProtocolError) as error:
        print(f"wmrlab.serve_controller: {error}", file=sys.stderr)
        return 1
    except Exception as error:  # the law's own exception: serve() has reported it to the server and logged it
        if not getattr(error, "wmrlab_reported", False):
            traceback.print_exc()
        return 1
    finally:
        if link is not None:
            link.close()
    if ending.status not in GOOD_ENDINGS:
        print(f"wmrlab.serve_controller: the run ended {ending.status}: {ending.message}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
