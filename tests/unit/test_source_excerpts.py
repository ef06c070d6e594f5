"""wormfield.source_excerpts: Taichi's per-node source excerpts cached, their text
unchanged."""

import pytest
import taichi as ti
from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

from wormfield import source_excerpts
from wormfield.mechanics import terrain
from wormfield.mechanics.geometry import build, placed
from wormfield.mechanics.params import BodyParams


def test_the_cached_excerpt_is_taichis_own_for_every_node_of_the_bodys_kernel(monkeypatch):
    """The body's substep kernel compiled with every excerpt asked both ways: the cache's
    answer against Taichi's own formatting of the same node, and the cache answers
    repeats (the inlined functions and unrolled loops)."""
    from wormfield.mechanics.body import Body

    assert source_excerpts.memoise()  # runtime.init installed it; a second call keeps it
    cached = ASTTransformerContext.get_pos_info
    asked, differ = [], []

    def both(ctx, node):
        text = cached(ctx, node)
        own = cached.original(ctx, node)
        asked.append(text)
        if text != own:
            differ.append((text, own))
        return text

    monkeypatch.setattr(ASTTransformerContext, "get_pos_info", both)
    g = build(BodyParams())
    body = Body(g)
    body.reset(placed(g, terrain.flat()))
    body.step(1)
    assert len(asked) > 1000 and not differ, differ[:2]
    assert len(set(asked)) < len(asked) / 2  # repeats: what the cache saves


def test_a_kernel_compile_error_still_shows_where():
    """A compile error's message keeps Taichi's excerpt: file, line, the caret."""

    @ti.kernel
    def broken() -> ti.f64:
        return not_defined_anywhere * 2.0  # noqa: F821

    with pytest.raises(ti.TaichiCompilationError) as e:
        broken()
    text = str(e.value)
    assert __file__ in text and "in broken" in text and "not_defined_anywhere" in text and "^" in text, text
