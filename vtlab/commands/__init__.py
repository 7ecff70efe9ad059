"""Command groups of the vtlab CLI."""
