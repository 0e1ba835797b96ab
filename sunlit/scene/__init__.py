"""Renderer-agnostic scene description."""
from sunlit.scene.description import (
                                      PASS_NAMES,
                                      AreaLight,
                                      Backdrop,
                                      BandsTexture,
                                      CheckerTexture,
                                      Envmap,
                                      GradientSky,
                                      Material,
                                      Mesh,
                                      PanoramaCamera,
                                      PhotoComposite,
                                      PhysicalSky,
                                      PointLight,
                                      Portal,
                                      ProxyPlane,
                                      RenderSettings,
                                      Scene,
                                      SceneObject,
                                      ShadowCatcher,
                                      SpotLight,
                                      Sun,
                                      SunlightMap,
)

__all__ = ["PASS_NAMES", "AreaLight", "Backdrop", "BandsTexture", "CheckerTexture", "Envmap", "GradientSky",
           "Material", "Mesh", "PanoramaCamera", "PhotoComposite", "PhysicalSky", "PointLight", "Portal", "ProxyPlane",
           "RenderSettings", "Scene", "SceneObject", "ShadowCatcher", "SpotLight", "Sun", "SunlightMap"]
