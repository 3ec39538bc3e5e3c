"""Splitting the C that CasADi generates for an SX function into chunk functions, so that the
C compiler takes a fraction of its memory and time.

CasADi writes an SX function as one straight-line C function: the Hessian of a wrapped
muscle model's DEL is about 200,000 statements on 10,000 local variables, and gcc needs
1.6-1.9 GB and 25 s for it at -O0 (2.6 GB and 86 s at -O1): its working data for one
function grow faster than linearly with the function's size. :func:`split_source` cuts such a
body into consecutive chunks of :data:`CHUNK_STATEMENTS` statements, each a function of its
own that is not inlined; a variable a chunk reads before it writes it comes from the work
vector ``w`` (slot = the variable's number), and a variable a later chunk reads is stored
there at the chunk's end. The exported ``*_work`` functions then ask for those slots, so
CasADi's ``external`` allocates them. The statements themselves are not changed.

Only the format CasADi 3.8 writes for SX functions is split (one statement per line: an
assignment to a local ``aN`` or a guarded write to ``res``; no work vector of its own, one
caller); any other function is left as it is. The compiled library is checked against the SX
functions at random inputs before it is installed (:mod:`biooc.transcription.cache_compile`).
"""

from __future__ import annotations

import itertools
import re

CHUNK_STATEMENTS = 200
"""Statements per chunk function. On the largest entry (shelf's DEL, 6.6 MB of C, 2026-12-24,
gcc 12.2, 2 cores): one function at -O0 1,884 MB and 26.5 s; chunks of 200 statements at -Og
640 MB and 33 s (500: 590 MB and 42 s; 100: 720 MB and 31 s), and its Hessian about 20 %
faster than the one function at -O0 (2,000-statement chunks at -O0: 580 MB and 17 s, but
25-45 % slower)."""

_SIGNATURE = (
    r"\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\)"
)
_HEAD = re.compile(r"^static int (casadi_f\d+)" + _SIGNATURE + r" \{$")
_DECLARATION = re.compile(r"^  casadi_real a\d+(, a\d+)*;$")
_ASSIGNMENT = re.compile(r"^  (a\d+)=([^;]*);$")
_RESULT = re.compile(r"^  if \(res\[\d+\]!=0\) res\[\d+\]\[\d+\]=([^;]*);$")
_VARIABLE = re.compile(r"\ba\d+\b")
_WORK_SIZE = r"(CASADI_SYMBOL_EXPORT int {name}_work{suffix}\(casadi_int \*sz_arg, casadi_int\* sz_res, casadi_int \*sz_iw, casadi_int \*sz_w\) \{{[^}}]*?if \(sz_w\) \*sz_w = )0({unit};)"  # noqa: E501


def split_source(text: str, statements: int | None = None) -> tuple[str, int]:
    """``text`` (generated C) with every function body of more than ``statements`` (default
    :data:`CHUNK_STATEMENTS`) statements split into chunk functions, and the number of
    functions split."""
    statements = statements or CHUNK_STATEMENTS
    lines = text.split("\n")
    out: list[str] = []
    split, i = 0, 0
    work_sizes: dict[str, int] = {}
    while i < len(lines):
        head = _HEAD.match(lines[i])
        end = lines.index("}", i) if head else i
        body = lines[i + 1 : end]
        chunked = _split_function(head.group(1), body, statements) if head else None
        if chunked is None:
            out.extend(lines[i : end + 1])
            i = end + 1
            continue
        functions, main_body, slots = chunked
        out.extend(functions)
        out.append(lines[i])
        out.extend(main_body)
        out.append("}")
        work_sizes[head.group(1)] = slots
        split += 1
        i = end + 1
    result = "\n".join(out)
    for fn, slots in work_sizes.items():
        result = _set_work_size(result, fn, slots)
        if result is None:
            return text, 0  # a caller this module does not know: nothing split
    return result, split


def _split_function(name: str, body: list[str], statements: int):
    """(chunk function lines, the body that calls them, work slots) for one function, or
    None where it is short or not in the format this module knows."""
    if not body or body[-1] != "  return 0;":
        return None
    n_decl = 0
    while n_decl < len(body) - 1 and _DECLARATION.match(body[n_decl]):
        n_decl += 1
    stmts = body[n_decl:-1]
    if len(stmts) <= statements:
        return None
    reads: list[list[str]] = []
    writes: list[str | None] = []
    for s in stmts:
        m = _ASSIGNMENT.match(s)
        if m:
            reads.append(_VARIABLE.findall(m.group(2)))
            writes.append(m.group(1))
            continue
        m = _RESULT.match(s)
        if m is None:
            return None  # a statement of another kind (a call, a loop, the work vector)
        reads.append(_VARIABLE.findall(m.group(1)))
        writes.append(None)
    chunks = list(itertools.pairwise([*range(0, len(stmts), statements), len(stmts)]))
    inputs, written = [], []
    for lo, hi in chunks:
        seen: set[str] = set()
        needs: set[str] = set()
        for k in range(lo, hi):
            needs.update(v for v in reads[k] if v not in seen)
            if writes[k] is not None:
                seen.add(writes[k])
        inputs.append(needs)
        written.append(seen)
    # a chunk stores what a later chunk reads before writing, where no chunk between writes it
    stores: list[set[str]] = [set() for _ in chunks]
    needed: set[str] = set()
    for c in range(len(chunks) - 1, -1, -1):
        stores[c] = written[c] & needed
        needed = (needed - written[c]) | inputs[c]
    if needed:
        return None  # a read before any write: not a function this module knows

    def slot(v: str) -> int:
        return int(v[1:])

    functions, calls = [], []
    slots = 0
    for c, (lo, hi) in enumerate(chunks):
        local = sorted(inputs[c] | written[c], key=slot)
        chunk = f"{name}_c{c}"
        functions.append(
            f"static __attribute__((noinline)) void {chunk}"
            "(const casadi_real** arg, casadi_real** res, casadi_real* w) {"
        )
        for k in range(0, len(local), 12):
            functions.append("  casadi_real " + ", ".join(local[k : k + 12]) + ";")
        functions.extend(f"  {v}=w[{slot(v)}];" for v in sorted(inputs[c], key=slot))
        functions.extend(stmts[lo:hi])
        functions.extend(f"  w[{slot(v)}]={v};" for v in sorted(stores[c], key=slot))
        functions.extend(["}", ""])
        calls.append(f"  {chunk}(arg, res, w);")
        used = [slot(v) for v in inputs[c] | stores[c]]
        slots = max(slots, max(used, default=-1) + 1)
    return functions, [*calls, "  return 0;"], slots


def _set_work_size(text: str, fn: str, slots: int) -> str | None:
    """``text`` with the work-vector size of the one exported function that calls ``fn``
    set to ``slots``; None where ``fn`` has another caller or the sizes are not where
    CasADi writes them."""
    caller = re.compile(
        r"CASADI_SYMBOL_EXPORT int (\w+)" + _SIGNATURE + r"\{\n  return " + fn
        + r"\(arg, res, iw, w, mem\);\n\}"
    )  # fmt: skip
    callers = caller.findall(text)
    if len(callers) != 1 or len(re.findall(r"\b" + fn + r"\(", text)) != 2:
        return None
    for suffix, unit, value in (
        ("", "", str(slots)),
        ("_bytes", r"\*sizeof\(casadi_real\)", str(slots)),
    ):
        pattern = re.compile(_WORK_SIZE.format(name=callers[0], suffix=suffix, unit=unit))
        text, n = pattern.subn(lambda m, v=value: m.group(1) + v + m.group(2), text, count=1)
        if n != 1:
            return None
    return text


PART_BYTES = 1_500_000
"""C per translation unit when the chunk functions are compiled as files of their own
(:func:`split_files`): gcc keeps a whole file's parse in memory, so that one file of chunk
functions still takes 640 MB for shelf's DEL; in files of about 1.5 MB each compile takes
about 200-300 MB (2026-12-24), and the files compile in parallel."""

_CHUNK_DEFINITION = re.compile(
    r"^static __attribute__\(\(noinline\)\) void (casadi_f\d+_c\d+)"
    r"(\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_real\* w\)) \{\n.*?^\}\n",
    re.S | re.M,
)
_CONFIGURATION = "\n/* Configuration this file was compiled with */"
_PRELUDE_LINE = re.compile(r"^(#|/\*|\}|casadi_real casadi_\w+\(|extern \"C\" \{$)")
_HIDDEN = '__attribute__((visibility("hidden"))) void '


def split_files(text: str, part_bytes: int | None = None) -> tuple[str, list[str]] | None:
    """The output of :func:`split_source` as one main file, in which the chunk functions are
    declared, and files of the chunk functions (about ``part_bytes``, default
    :data:`PART_BYTES`, each), to be compiled on their own and linked into one library; each
    part has the file's prelude with CasADi's helper functions made static. None where there
    are no chunk functions or the prelude holds anything but macros, comments and helpers
    returning ``casadi_real``."""
    part_bytes = part_bytes or PART_BYTES
    chunks = list(_CHUNK_DEFINITION.finditer(text))
    cut = text.find(_CONFIGURATION)
    if not chunks or cut < 0 or cut > chunks[0].start():
        return None
    prelude = text[:cut]
    for line in prelude.split("\n"):
        if line and not line[0].isspace() and not _PRELUDE_LINE.match(line):
            return None
    prelude = re.sub(r"^casadi_real casadi_", "static casadi_real casadi_", prelude, flags=re.M)
    closing = '\n#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'
    parts, current, size = [], [], 0
    for m in chunks:
        current.append(m.group(0).replace("static __attribute__((noinline)) void ", _HIDDEN, 1))
        size += len(m.group(0))
        if size >= part_bytes:
            parts.append(prelude + "\n" + "".join(current) + closing)
            current, size = [], 0
    if current:
        parts.append(prelude + "\n" + "".join(current) + closing)
    main = _CHUNK_DEFINITION.sub(lambda m: f"{_HIDDEN}{m.group(1)}{m.group(2)};\n", text)
    return main, parts
