"""Small fixes for how viser 1.1.1's viewer behaves in a classroom (one module each)."""
