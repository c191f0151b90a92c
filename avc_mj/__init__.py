"""avc-mj: flexible wings with tilted piezoelectric patches, modelled twice.

The modal model (:mod:`avc_mj.modal.model`) and the MuJoCo model (:mod:`avc_mj.mj.build`,
:mod:`avc_mj.mj.sim`) are built from the same wing file (:mod:`avc_mj.config.wing`) so that each
checks the other.
"""

__version__ = "0.1.0"
