"""Regenerate known_gaps.py from a recorded harness run:

    HANDDYN_BAD_INPUT_RECORD=/tmp/gaps.jsonl python -m pytest tests/test_bad_input.py
    python -m tests._bad_input.gaps /tmp/gaps.jsonl

The recording holds every case that got through (known gaps included). The list can only shrink by fixing the
library (a fixed case is then flagged stale by the harness); it must never grow to hide a new gap: a new function must
reject bad input before it is merged, and this script refuses to add a case that is not already listed (unless
``--allow-new``, e.g. for a corruption kind added to the harness itself).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HEADER = '''"""Cases the bad-input harness knows to get through (issue 13 follow-up), written by _bad_input/gaps.py.

Each entry is (public name, argument, corruption) -> what the call did instead of raising a handdyn error that names
the argument. The harness skips these and fails on any other; fix the library, then delete the line.
"""

KNOWN_GAPS: dict[tuple[str, str, str], str] = {
'''


def main(path: str, allow_new: bool = False) -> None:
    rows = sorted({tuple(json.loads(line)) for line in Path(path).read_text().splitlines() if line.strip()})
    from .known_gaps import KNOWN_GAPS

    new = [r for r in rows if tuple(r[:3]) not in KNOWN_GAPS]
    if new and not allow_new:  # the ratchet only shrinks: a new gap is fixed in the library, not listed here
        print(f"{len(new)} cases not in known_gaps.py got through (fix them, or pass --allow-new):")
        for r in new:
            print("  ", *r)
        sys.exit(1)
    out = [HEADER]
    for name, arg, how, problem in rows:
        out.append(f"    ({name!r}, {arg!r}, {how!r}):\n        {problem[:100]!r},\n")
    out.append("}\n")
    Path(__file__).with_name("known_gaps.py").write_text("".join(out))
    print(f"{len(rows)} known gaps written")


if __name__ == "__main__":
    main(sys.argv[1], allow_new="--allow-new" in sys.argv[2:])
