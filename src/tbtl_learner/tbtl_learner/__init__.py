"""CMA-ES policy search, Tucker latent skills, transfer, demonstrations and the learner node."""
