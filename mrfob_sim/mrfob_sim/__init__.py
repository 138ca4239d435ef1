"""mrfob_sim package."""
