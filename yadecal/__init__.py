"""yadecal: calibrate YADE DEM micro-parameters against a Jenike shear test."""

__version__ = "0.1.0"
