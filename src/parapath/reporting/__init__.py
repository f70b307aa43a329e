"""Reporting: figures and self-contained HTML reports for parapath results."""
