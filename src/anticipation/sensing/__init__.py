"""The ``sensing`` layer (see DESIGN.md)."""
