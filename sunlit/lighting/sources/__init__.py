"""Light sources of a scanned room or an HDR panorama (light-source paper §4).

- :mod:`.hdr_relight`   §4.1: the scan's mesh relit from its auto-exposed frames (Eqs. 1-2);
- :mod:`.detection`     §4.2: lights on a panorama's illuminance map (Eq. 3; blur, peak, flood fill,
                        cone, spherical Gaussian);
- :mod:`.power`         the strength of clipped lights from the surfaces they light;
- :mod:`.sun_disk`      the sun in a light probe: found by the detector, its disk and halo filled from
                        the sky around, its direction, irradiance and clipping measured (the
                        projective paper's Eq. 2 "excluding the sun").
"""
