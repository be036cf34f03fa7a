"""The ``denoise`` layer (see DESIGN.md)."""
