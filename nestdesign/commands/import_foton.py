"""``nestdesign import-foton FILE --module NAME``: a running foton filter as a spec compensator."""

from __future__ import annotations

import sys

import yaml

from nestdesign.atomic import atomic_write_text
from nestdesign.errors import ExportError
from nestdesign.export.foton_import import import_foton
from nestdesign.jsonio import dumps_json
from nestdesign.provenance import plain

NAME = "import-foton"
HELP = "read a foton module's sections into a zpk compensator block for a spec"
DESCRIPTION = (
    "Cascade the chosen sections of one module of a foton/RCG filter file, map the discrete filter "
    "back to a continuous zpk with the inverse Tustin map, and print the loop keys (fs_hz, "
    "discretization: tustin, compensator) that reproduce it in a spec, so today's controller can "
    "be analysed before a new one is tuned."
)


def _sections(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        return [int(t.replace("FM", "").replace("fm", "")) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ExportError(f"--sections {text!r}: expected filter module numbers like 1,2,5") from None


def add_arguments(p) -> None:

    p.add_argument("file", metavar="FILE", help="foton filter file")
    p.add_argument("--module", required=True, metavar="NAME", help="filter module name")
    p.add_argument("--sections", default=None, metavar="1,2,...",
                   help="filter modules to cascade, 1-based (FM1 = 1); default every non-empty one")
    p.add_argument("-o", "--out", default=None, metavar="OUT.yaml",
                   help="also write the loop keys as a YAML file")
    p.add_argument("--json", action="store_true", help="print JSON instead of YAML")


def run(args) -> int:

    r = import_foton(args.file, args.module, sections=_sections(args.sections))
    loop = plain(r.spec_loop())
    header = (f"# {r.module} from {r.source}: FM{','.join(map(str, r.sections))} "
              f"({', '.join(r.names)}) at {r.fs_hz:g} Hz; with discretization tustin at this "
              f"fs_hz the block reproduces the running filter to {r.block_error:.2g} (relative)\n")
    text = yaml.safe_dump(loop, sort_keys=False, default_flow_style=None, width=100)
    if args.out:
        atomic_write_text(args.out, header + text)
    if args.json:
        sys.stdout.write(dumps_json({"module": r.module, "source": r.source, "sections": list(r.sections),
                                     "names": list(r.names), "block_error": r.block_error,
                                     "loop": loop}) + "\n")
    else:
        sys.stdout.write(header + text)
    return 0
