"""The arm (MuJoCo model and plant) and the reaching tasks built on it."""
