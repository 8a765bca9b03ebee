"""Puts tests/ on sys.path (pytest's prepend import mode) so test folders share tests/tiny_model.py."""
