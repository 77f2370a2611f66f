"""The MJCF models, shipped as the package data of ``tasks.models`` (see ``tasks.arm.model_path``)."""
