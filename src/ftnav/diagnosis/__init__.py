"""ftnav.diagnosis."""
