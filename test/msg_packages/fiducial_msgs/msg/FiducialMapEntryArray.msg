FiducialMapEntry[] fiducials
