"""The example houses, installed as the data-only package ``cpscene.examples`` (see README.md)."""
