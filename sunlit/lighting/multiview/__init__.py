"""Rich intrinsic images from several photos (multi-view paper).

- :mod:`.illumination`   §5: sun, sky and indirect light at the reconstructed points by ray casting;
- :mod:`.visibility`     §6: the points' sun visibility from candidate reflectance curves (mean shift,
                         Eq. 15's optimisation);
- :mod:`.propagation`    §7.1: the points' illumination propagated over the image (Eq. 17);
- :mod:`.separation`     §7.2: split into sun, sky and indirect by matting and Eq. 20's least squares,
                         the shadow boundaries inpainted;
- :mod:`.layers`         §7 on one view: the two above, solved small for a large view and carried back;
- :mod:`.sky`            appendix: a Perez sky fitted to the views' sky pixels when there is no probe;
- :mod:`.colour`         the views' exposure check, the gray card (appendix Eqs. 21-22), the daylight white
                         balance without one;
- :mod:`.edits`          §8: recolouring a material, warming the sun.

The sun from the views' shadows is a sun estimator: :mod:`sunlit.lighting.sun.multiview`.
"""
