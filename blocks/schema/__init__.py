"""The JSON Schema of diagram files (``diagram.schema.json``), shipped as package data."""
