"""ilcl_lite."""
