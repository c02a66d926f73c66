"""``nestdesign schema [-o FILE]``: the JSON Schema of the spec format, for editors."""

from __future__ import annotations

import sys

from nestdesign.atomic import atomic_write_text
from nestdesign.commands._common import dumps_json
from nestdesign.spec.schema import json_schema

NAME = "schema"
HELP = "print (or write) the JSON Schema of the spec format"


def add_arguments(p) -> None:
    p.add_argument("-o", "--output", help="write to this file instead of stdout")


def run(args) -> int:

    text = dumps_json(json_schema()) + "\n"
    if args.output:
        atomic_write_text(args.output, text)
    else:
        sys.stdout.write(text)
    return 0
