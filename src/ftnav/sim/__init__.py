"""ftnav.sim."""
