"""Cases the bad-input harness knows to get through (issue 13 follow-up), written by _bad_input/gaps.py.

Each entry is (public name, argument, corruption) -> what the call did instead of raising a handdyn error that names
the argument. The harness skips these and fails on any other; fix the library, then delete the line.
"""

KNOWN_GAPS: dict[tuple[str, str, str], str] = {
}
