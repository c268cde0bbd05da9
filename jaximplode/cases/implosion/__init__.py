"""The ``implosion`` case kind, one concept per module: :mod:`.defaults` (the schema),
:mod:`.geometry` (cell size, fluid nodes, sensors), :mod:`.validate`, :mod:`.predict` (the
collapse-pressure predictor and the thickness calibration), :mod:`.build` (the coupled
model), :mod:`.run` and :mod:`.report`. The kind is registered by
:mod:`jaximplode.cases.implosion_kind`, which re-exports the names other code uses."""
