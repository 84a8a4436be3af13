"""ftnav.perception."""
