"""The arrangement stage's geometry and rules (no ortools): clearance and relation rules
(``rules``), the room on the layout grid (``spec``), the exact checks of a layout (``check``) and
the placement of objects that do not stand on the floor (``mounted``). The CP-SAT model is
``cpscene.models.layout``; docs/arrangement.md describes the whole stage."""
