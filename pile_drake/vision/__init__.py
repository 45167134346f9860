"""From carrots or photos to the N x N pile image (no Drake): rasterising, colour photos,
and the four ArUco board markers (layout, printable sheet, detection, calibration)."""
