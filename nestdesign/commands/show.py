"""``nestdesign show SPEC``: print the resolved spec (after +inherit and --set)."""

from __future__ import annotations

import sys

import yaml

from nestdesign.commands._common import add_spec_arguments, load_spec_from_args

NAME = "show"
HELP = "print the resolved spec (after +inherit and --set)"


def add_arguments(p) -> None:
    add_spec_arguments(p)


def run(args) -> int:
    spec = load_spec_from_args(args)
    sys.stdout.write(f"# resolved from {spec.source_path}\n# sha256 {spec.resolved_sha256}\n")
    sys.stdout.write(yaml.safe_dump(spec.to_yaml_dict(), sort_keys=False))
    return 0
