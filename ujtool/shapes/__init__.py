"""Shapes of a described robot: the forward estimate (tendon displacements -> shape),
the inverse (tip -> displacements) and the workspace."""
