"""The sun's direction (and strength), one estimator per file.

Every estimator is a function ``SunEvidence -> SunResult`` (:mod:`.evidence`, :mod:`.result`); the driver
(:mod:`.estimate`) holds the ordered lists for indoor and outdoor photos and refines the first answer.

============================  =====================================================================
file                          what it estimates from (paper, equation)
============================  =====================================================================
:mod:`.envmap`                a given envmap's brightest direction (projective shading §3.1.2)
:mod:`.visibility`            screen-space visibility through the depth map (projective §3.1.2)
:mod:`.opening`               the sunlit patch of a window out of view (sunlit's, on §3.1.2, Fig. 5)
:mod:`.occluders`             the occluders in view thrown onto the ground (outdoors)
:mod:`.shading_fit`           a directional light + ambient fitted to the shading per normal cluster
:mod:`.edge_plane`            the shadow edges' plane with an elevation prior (Fig. 5)
:mod:`.sky`                   the visible sky's Perez fit (outdoor legacy-photo §2.1-2.2), the sky check
:mod:`.user_lines`            lines the user draws: occluder -> shadow points; an object and its shadow
                              (outdoor §2.2)
:mod:`.multiview`             the proxy's shadows over the reconstructed points (multi-view paper §5-6)
:mod:`.shadow_edges`          the shadow edges and the refinement by them (Fig. 5)
:mod:`.regions`               sunlit and shadowed pixels (§3.1.2's threshold), material patches dropped
:mod:`.response`              a shadow edge told from a paint / tile / material edge in the photo
                              (Finlayson et al. 2006; issue 27 items 4-5)
:mod:`.search`                the hemisphere search and the rivals
:mod:`.irradiance`            the sun's irradiance from the shading
============================  =====================================================================
"""
