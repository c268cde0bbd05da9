"""The ``fluid`` case kind, one concept per module: :mod:`.defaults` (the schema and the
name tables), :mod:`.number`, :mod:`.materials`, :mod:`.axes` (the grid section),
:mod:`.validate`, :mod:`.build`, :mod:`.run` and :mod:`.report`. The kind is registered
by :mod:`jaximplode.cases.fluid_kind`, which re-exports the names other code uses."""
