"""Adapters to other frameworks' APIs (imported on demand: each needs its framework)."""
