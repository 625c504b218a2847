"""python3 -m wmrlab: a few client calls from the shell (the library is the real interface)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import List, Optional

from . import ApiError, Client, ConnectionFailed


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m wmrlab", description="wmrlab server client (docs/python.md)")
    parser.add_argument("--url", default="http://127.0.0.1:8080", help="the server (default %(default)s)")
    parser.add_argument("--token", default=None, help="the server's --token, if it has one")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("health", help="the server's health")
    commands.add_parser("presets", help="list the presets")
    run = commands.add_parser("run", help="run a preset, wait, print the record")
    run.add_argument("preset")
    run.add_argument("--set", action="append", default=[], metavar="POINTER=JSON",
                     help="an override, e.g. /duration=5 (repeatable)")
    get = commands.add_parser("get", help="print one run's record")
    get.add_argument("id", type=int)
    args = parser.parse_args(argv)

    client = Client(args.url, args.token)
    try:
        if args.command == "health":
            print(json.dumps(client.health(), indent=2))
        elif args.command == "presets":
            for preset in client.presets():
                print(f"{preset['name']:32} {preset.get('controller') or '':24} {preset.get('plant') or ''}")
        elif args.command == "run":
            overrides = {}
            for item in args.set:
                pointer, _, value = item.partition("=")
                overrides[pointer] = json.loads(value)
            record = client.run(args.preset, overrides).data
            record.pop("events", None)
            print(json.dumps(record, indent=2))
        elif args.command == "get":
            print(json.dumps(client.get_run(args.id).data, indent=2))
    except (ApiError, ConnectionFailed) as error:
        print(f"wmrlab: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
