"""The fuzz suite (issue 12): a package, so its conftest does not shadow test/conftest.py."""
