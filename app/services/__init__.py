"""Read-side services the HTTP routes call."""
