"""Files: the CSV/XDMF/VTK writers and the summary (outputs), logging, the pipette outline,
and the README config reference generator."""
