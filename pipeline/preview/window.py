"""`furpipe view`: the same renderer in a window (glfw), with an orbit camera and fur controls.

A small viewer class with event methods, in moderngl-window's style: glfw calls `on_key`,
`on_button`, `on_move` and `on_scroll`; `draw` renders one frame; `run` loops until closed.
"""
from __future__ import annotations

import os
from dataclasses import replace

from ..errors import InputError
from .controls import drag, step_length, zoom
from .render import BACKGROUND


class Viewer:
    """An asset in a window: drag to orbit, scroll to zoom; Up/Down fur length, +/- shells,
    L level of detail, F fins, Esc quits. Plays the stage's animation in real time."""

    def __init__(self, glfw, window, renderer, camera):
        from .gl import RenderOptions
        self.glfw, self.win, self.r = glfw, window, renderer
        self.camera = self.first = camera
        self.opts = RenderOptions()
        self.prim = next(iter(renderer.index.prims.values()))
        self.length = self.prim.params.length
        self.shells = min(self.prim.params.shell_count, self.prim.layers)
        self.drag = None
        self.frames = 0
        start, end, tps = renderer.scene.time_range()
        self.time_range = (start, end, tps) if end > start else None
        glfw.set_key_callback(window, self.on_key)
        glfw.set_mouse_button_callback(window, self.on_button)
        glfw.set_cursor_pos_callback(window, self.on_move)
        glfw.set_scroll_callback(window, self.on_scroll)

    # -- events ---------------------------------------------------------------------------------
    def on_key(self, win, key, scancode, action, mods) -> None:
        g = self.glfw
        if action not in (g.PRESS, g.REPEAT):
            return
        if key == g.KEY_ESCAPE:
            g.set_window_should_close(win, True)
        elif key in (g.KEY_UP, g.KEY_DOWN):
            self.length = step_length(self.length, 1 if key == g.KEY_UP else -1)
        elif key in (g.KEY_EQUAL, g.KEY_KP_ADD):
            self.shells = min(self.shells + 1, self.prim.layers)
        elif key in (g.KEY_MINUS, g.KEY_KP_SUBTRACT):
            self.shells = max(self.shells - 1, 1)
        elif key == g.KEY_F:
            self.opts = replace(self.opts, fins=not self.opts.fins)
        elif key == g.KEY_L:
            self.opts = replace(self.opts, lod=not self.opts.lod)

    def on_button(self, win, button, action, mods) -> None:
        self.drag = self.glfw.get_cursor_pos(win) if action == self.glfw.PRESS else None

    def on_move(self, win, x, y) -> None:
        if self.drag is not None:
            x0, y0 = self.drag
            self.camera = drag(self.camera, x - x0, y - y0)
            self.drag = (x, y)

    def on_scroll(self, win, dx, dy) -> None:
        self.camera = zoom(self.camera, self.first, dy)       # glfw: dy > 0 scrolls away from the user

    # -- frames ---------------------------------------------------------------------------------
    def draw(self) -> None:
        """One frame into the window's framebuffer, at the animation's current time."""
        g, r, ctx = self.glfw, self.r, self.r.ctx
        w, h = g.get_framebuffer_size(self.win)
        ctx.screen.use()
        ctx.viewport = (0, 0, w, h)
        ctx.clear(*BACKGROUND, 1.0, depth=1.0)
        opts = replace(self.opts, fur_length=self.length, shells=None if self.opts.lod else self.shells)
        if self.time_range is not None:
            start, end, tps = self.time_range
            r.set_time(start + ((g.get_time() * tps) % max(end - start, 1e-9)))
        r.index.sync()
        drawn = r.delegate.render(self.camera, (max(w, 1), max(h, 1)), opts, r.scene.time_seconds())
        n = drawn.get(self.prim.path, self.shells)
        g.set_window_title(self.win, f"furpipe view  length {self.length:.4g}  shells {n}"
                                     f"{' (LOD)' if opts.lod else ''}  fins {'on' if opts.fins else 'off'}")
        g.swap_buffers(self.win)
        self.frames += 1

    def run(self, max_frames: int | None = None) -> int:
        """Draw until the window closes (or max_frames, for tests). Returns frames drawn."""
        g = self.glfw
        while not g.window_should_close(self.win) and (max_frames is None or self.frames < max_frames):
            self.draw()
            g.poll_events()
        return self.frames


def run_window(asset, size=(960, 720), max_frames: int | None = None, camera=None) -> int:
    """Open a window and draw until closed (or max_frames, for tests). Returns frames drawn.

    camera : optional callable(renderer) -> Camera, the first view (default: the framing camera)."""
    try:
        import glfw
    except ImportError:
        raise InputError(None, "furpipe view needs the glfw package: pip install glfw") from None
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise InputError(None, "furpipe view needs a display (none found: DISPLAY is not set). "
                               "Use furpipe preview -o out.png headless, or run under xvfb-run.")
    if not glfw.init():
        raise InputError(None, "furpipe view could not open a window: glfw cannot reach the display "
                               f"{os.environ.get('DISPLAY', '')!r}. Use furpipe preview -o out.png instead.")
    import moderngl

    from .render import Renderer
    try:
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        win = glfw.create_window(size[0], size[1], f"furpipe view: {asset}", None, None)
        if not win:
            raise InputError(None, "furpipe view could not create an OpenGL 3.3 window on this display")
        glfw.make_context_current(win)
        r = Renderer(asset, ctx=moderngl.create_context(require=330))
        return Viewer(glfw, win, r, camera(r) if camera else r.default_camera()).run(max_frames)
    finally:
        glfw.terminate()
