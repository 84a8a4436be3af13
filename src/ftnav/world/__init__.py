"""ftnav.world."""
