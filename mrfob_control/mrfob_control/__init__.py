"""mrfob_control package."""
