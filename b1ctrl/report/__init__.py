"""Figures and document builders (HTML + PDF) of the reports."""
from b1ctrl.report.document import Report, Section

__all__ = ["Report", "Section"]
