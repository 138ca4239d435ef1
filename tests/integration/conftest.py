"""Integration tests use the shared ``ros`` fixture of tests/conftest.py."""
