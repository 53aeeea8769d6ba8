"""Run files: one module per file format (schema, writer, reader, format_version)."""
