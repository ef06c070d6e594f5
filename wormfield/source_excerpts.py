"""Taichi's front end, made to format each kernel source excerpt once.

While it turns a kernel's Python into its IR, Taichi 1.7 formats, for every statement and
expression it visits, the source excerpt its error messages would show (file, line, the
line wrapped with a caret marker under the node). A ``ti.func`` is parsed anew at every
call site and a ``ti.static`` loop visits its body once per unrolled pass, so the same
excerpts are formatted over and over: building the default simulation and its first
control step asks for 24,370 excerpts, 4,735 of them distinct, and without the cache
the two took 6.3 s against 5.6 s with it, a second simulation in the same process 6.0 s
against 4.9 s (one run of ``python studies/device/bench_compile.py``, compiled as the tests
compile; these vary by a few tenths between runs).

``memoise`` wraps Taichi's formatting in a cache keyed by everything the excerpt is made
from, so the text is Taichi's own, character for character (``tests/unit/test_source_excerpts.py``
compares the two on every node of the body's kernel); only the repeats are saved.
Where Taichi's front end is not the one this was written against, nothing is changed.
"""

from __future__ import annotations

import functools


def _key(ctx, node) -> tuple:
    """What Taichi's ``get_pos_info`` reads: the function's file, name and place in it
    (which fix its source lines), the node's span and kind and, for a compound
    statement, where its body starts."""
    body = getattr(node, "body", None)
    first_of_body = body[0].lineno if isinstance(body, list) and body else None
    return (ctx.file, ctx.func.func.__name__, ctx.lineno_offset, ctx.indent, type(node).__name__,
            node.lineno, node.col_offset, getattr(node, "end_lineno", None),
            getattr(node, "end_col_offset", None), first_of_body)


def memoise() -> bool:
    """Cache Taichi's source excerpts for the rest of the process; True where it did
    (or had), False where Taichi's front end lacks the method this wraps."""
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:
        return False
    original = getattr(ASTTransformerContext, "get_pos_info", None)
    if original is None:
        return False
    if getattr(original, "memoised", False):
        return True
    cache: dict = {}

    @functools.wraps(original)
    def get_pos_info(ctx, node):
        key = _key(ctx, node)
        text = cache.get(key)
        if text is None:
            text = cache[key] = original(ctx, node)
        return text

    get_pos_info.memoised = True
    get_pos_info.original = original
    ASTTransformerContext.get_pos_info = get_pos_info
    return True
