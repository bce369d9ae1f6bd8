"""The markdown report: data, tables, figures and sections, written by ``writer``."""
