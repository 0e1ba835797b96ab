"""Estimating what a scene folder lacks from its photo (the photo-only mode)."""
