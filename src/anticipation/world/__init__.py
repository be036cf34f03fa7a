"""The ``world`` layer (see DESIGN.md)."""
