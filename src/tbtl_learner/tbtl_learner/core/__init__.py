"""Pure learning core (no rclpy, ray or matplotlib): policy classes, rollouts, the evaluator interface and the
process pool, CMA-ES learners, Tucker latent skills, artifacts, demonstrations, cloning, sources and runs."""

__version__ = "0.1.0"  # recorded in artifacts as code_version (also in package.xml and setup.py)
