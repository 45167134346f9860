"""Push data (no Drake): collection of (image, action, image) pairs and chunked zarr datasets."""
