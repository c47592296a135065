"""Apply the Protocol's ``using-graph-uri`` / ``using-named-graph-uri`` to a SPARQL Update.

pyoxigraph takes no dataset for updates, so the protocol dataset becomes ``USING`` / ``USING NAMED``
clauses in front of the ``WHERE`` of every DELETE/INSERT operation (SPARQL 1.1 Protocol 2.2.3: the
same meaning). The IRIs were validated as IRIs by the protocol parser and are written as IRIREFs,
so nothing but an IRI can enter the text. An update that already has USING or WITH conflicts with the
parameters: 400, as the protocol requires. One linear scan over the text.
"""

from __future__ import annotations

import re

from app.sparql.protocol import ProtocolError

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def top_level_words(text: str) -> list[tuple[int, str]]:
    """(offset, upper-cased keyword) of the words outside braces, strings, IRIs and comments."""
    words: list[tuple[int, str]] = []
    depth, i, n = 0, 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j + 1
        elif c in "\"'":
            quote = c * 3 if text.startswith(c * 3, i) else c
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                j += 2 if text[j] == "\\" else 1
            i = j + len(quote)
        elif c == "<" and (m := re.match(r"<[^<>\"{}|^`\\\s]*>", text[i:])):
            i += m.end()
        elif c == "{":
            depth += 1
            i += 1
        elif c == "}":
            depth -= 1
            i += 1
        elif c in "?$":  # a variable: never a keyword
            m = _WORD.match(text, i + 1)
            i += 1 + (m.end() - m.start() if m else 0)
        elif (m := _WORD.match(text, i)) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] in ":_")):
            if depth == 0:
                words.append((i, m.group().upper()))
            i = m.end()
        else:
            i += 1
    return words


def apply_using(update: str, using: list[str] | None, using_named: list[str] | None) -> str:
    """The update with the protocol dataset inserted; unchanged when both lists are empty."""
    if not using and not using_named:
        return update
    words = top_level_words(update)
    if any(w in ("USING", "WITH") for _, w in words):
        raise ProtocolError(400, "the update has USING or WITH clauses: do not also send using-graph-uri / using-named-graph-uri")
    clause = " ".join([f"USING <{g}>" for g in using or []] + [f"USING NAMED <{g}>" for g in using_named or []])
    out, last = [], 0
    prev = ""
    for pos, w in words:
        if w == "WHERE" and prev != "DELETE":  # DELETE WHERE { } takes no USING
            out.append(update[last:pos])
            out.append(clause + " ")
            last = pos
        prev = w
    out.append(update[last:])
    return "".join(out)
