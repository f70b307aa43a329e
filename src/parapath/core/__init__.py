"""The foundation every layer may import: input errors, validators, batching."""
