"""Result files: the HDF5 layout, written atomically, and read back."""
