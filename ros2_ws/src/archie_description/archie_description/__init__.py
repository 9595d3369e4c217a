"""archie_description: the Archie robot model (parameter file, URDF, DH kinematics)."""
from .model import ArchieModel, Body, Joint, ModelError, default_params_path, load_model  # noqa: F401

__all__ = ["ArchieModel", "Body", "Joint", "ModelError", "default_params_path", "load_model"]
