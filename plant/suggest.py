"""Did-you-mean: the one helper every package's error messages use to suggest the closest of the known words."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

#: How alike a word and a suggestion must be (difflib's ratio, 0..1): 0.6 catches one or two wrong letters in a
#: short word (adaptve, paylod, --trust) without suggesting unrelated words.
CUTOFF = 0.6


def close(word: str, options: Iterable[str], n: int = 1) -> list[str]:
    """The up to n options closest to word, best first, ignoring case; an option that differs only in case first."""
    opts = list(dict.fromkeys(options))
    exact = [o for o in opts if o.lower() == word.lower()]
    lower = {o.lower(): o for o in reversed(opts)}
    near = [lower[m] for m in difflib.get_close_matches(word.lower(), list(lower), n=n, cutoff=CUTOFF)]
    return list(dict.fromkeys(exact + near))[:n]


def did_you_mean(word: str, options: Iterable[str], n: int = 1, quote: str = "") -> str:
    """'did you mean X?' (or 'X or Y?' for n > 1) naming the closest options, each inside quote; '' if none is close.

    The caller places it: `f"unknown case {w!r}" + (f"; {hint}" if (hint := did_you_mean(w, known)) else "")`.
    """
    near = close(word, options, n)
    return f"did you mean {' or '.join(f'{quote}{m}{quote}' for m in near)}?" if near else ""
