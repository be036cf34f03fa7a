"""The ``explore`` layer (see DESIGN.md)."""
