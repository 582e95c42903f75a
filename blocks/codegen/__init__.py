"""Standalone C for a part of a diagram (see docs/codegen.md)."""
