"""ftnav.planning."""
