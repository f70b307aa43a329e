"""Physics self-checks of any robot behind the protocol."""
