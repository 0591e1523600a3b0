"""rfggd."""
