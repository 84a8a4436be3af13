"""ftnav.experiments."""
