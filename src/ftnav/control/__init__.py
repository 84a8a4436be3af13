"""ftnav.control."""
