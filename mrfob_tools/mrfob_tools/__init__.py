"""mrfob_tools package."""
