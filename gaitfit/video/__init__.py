"""Point-light video: render a 3D trajectory to frames, track the dots back to joints."""
