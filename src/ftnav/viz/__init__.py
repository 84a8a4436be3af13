"""ftnav.viz."""
