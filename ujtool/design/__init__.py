"""Joint and link geometry (manifold3d) for `ujtool design`; exporters at the edge."""
