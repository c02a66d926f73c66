"""``nestdesign schema [-o FILE]``: the JSON Schema of the spec format, for editors."""

from __future__ import annotations

import sys

from ._common import dumps_json

NAME = "schema"
HELP = "print (or write) the JSON Schema of the spec format"


def add_arguments(p) -> None:
    p.add_argument("-o", "--output", help="write to this file instead of stdout")


def run(args) -> int:
    from ..atomic import atomic_write_text
    from ..spec import json_schema

    text = dumps_json(json_schema()) + "\n"
    if args.output:
        atomic_write_text(args.output, text)
    else:
        sys.stdout.write(text)
    return 0
