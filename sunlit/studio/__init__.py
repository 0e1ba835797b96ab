"""``sunlit studio``: the insertion workflow in the browser.

- :mod:`sunlit.studio.app`      the FastAPI server (endpoints, path and upload checks)
- :mod:`sunlit.studio.session`  an opened photo: overlays, and the insertion as the
                                ``sunlit insert`` request and command line
- :mod:`sunlit.studio.worker`   one render at a time in a worker process (queue,
                                progress, cancel)
- :mod:`sunlit.studio.demo`     the bundled example scene
- ``static/``                   the page (plain HTML, SVG and JavaScript, no build step)
"""
