#!/usr/bin/env python3
"""Lists the functions in src/ and include/ longer than a limit (default 150 lines).

A function is a brace block whose opening line is a function head: the text before
`{` ends in `)`, optionally followed by qualifiers (const, noexcept, override, final,
-> type, a member-initialiser list). Lambdas count as part of the function that holds
them. Exit 1 when some function is too long, so the suite can run it.

    python3 tools/function_lengths.py [--limit N] [--all]
"""
import argparse
import pathlib
import re
import sys

HEAD = re.compile(r"\)\s*(const|noexcept|override|final|mutable|\s|->\s*[\w:<>,\s*&]+)*$")
NOT_FUNCTION = re.compile(r"\b(if|for|while|switch|catch|return|sizeof|alignas|decltype)\s*\($")


def strip(text):
    """Removes comments, strings and character literals, keeping line breaks."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c in "\"'":
            if c == '"' and i > 0 and text[i - 1] == "R":  # raw string R"delim(...)delim"
                k = text.find("(", i)
                delim = ")" + text[i + 1:k] + '"'
                j = text.find(delim, k) + len(delim)
            else:
                j = i + 1
                while j < n and text[j] != c:
                    j += 2 if text[j] == "\\" else 1
                j += 1
            out.append(c + "\n" * text.count("\n", i, j) + c)
            i = j
        elif c == "#" and (i == 0 or text[i - 1] == "\n"):  # preprocessor line, with continuations
            j = i
            while True:
                k = text.find("\n", j)
                if k < 0 or text[k - 1] != "\\":
                    break
                j = k + 1
            i = n if k < 0 else k
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = strip(path.read_text())
    stack = []  # (is_function, start line)
    line = 1
    found = []
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c == "{":
            before = text[max(0, i - 400):i]
            head = before.rstrip()
            # a member-initialiser list: ") : a_(x), b_{y} {" ends in ')' or '}' after ':'
            is_fn = bool(HEAD.search(head)) and not NOT_FUNCTION.search(head.rstrip(")") + "(")
            inside_fn = any(entry[0] for entry in stack)
            name = ""
            if is_fn and not inside_fn:
                m = re.search(r"([\w:~<>=!+\-*/&|\[\]]+)\s*\([^()]*(\([^()]*\)[^()]*)*\)[^()]*$", head)
                name = m.group(1) if m else "?"
                if name in ("if", "for", "while", "switch", "catch"):
                    is_fn = False
            stack.append((is_fn and not inside_fn, line, name))
        elif c == "}" and stack:
            is_fn, start, name = stack.pop()
            if is_fn:
                found.append((name, start, line - start + 1))
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=int, default=150)
    ap.add_argument("--all", action="store_true", help="list every function over 60 lines")
    ap.add_argument("roots", nargs="*", default=["src", "include"])
    args = ap.parse_args()
    top = pathlib.Path(__file__).resolve().parent.parent
    shown = 60 if args.all else args.limit
    too_long = 0
    rows = []
    for root in args.roots:
        for p in sorted((top / root).rglob("*")):
            if p.suffix not in (".cpp", ".hpp"):
                continue
            for name, start, length in functions(p):
                if length > shown:
                    rows.append((length, f"{p.relative_to(top)}:{start}", name))
                if length > args.limit:
                    too_long += 1
    for length, where, name in sorted(rows, reverse=True):
        print(f"{length:5d}  {where}  {name}")
    if too_long:
        print(f"{too_long} function(s) longer than {args.limit} lines", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
