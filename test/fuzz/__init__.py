"""The fuzz suite: a package, so its conftest does not shadow test/conftest.py."""
