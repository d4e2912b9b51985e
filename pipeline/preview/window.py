"""`furpipe view`: the same renderer in a window (glfw), with an orbit camera and fur controls."""
from __future__ import annotations

import os
from dataclasses import replace



from ..errors import InputError


def run_window(asset, size=(960, 720), max_frames: int | None = None) -> int:
    """Open a window and draw until closed (or max_frames, for tests). Returns frames drawn."""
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

    from .gl import RenderOptions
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
        ctx = moderngl.create_context(require=330)
        r = Renderer(asset, ctx=ctx)
        cam = r.default_camera()
        prim = next(iter(r.index.prims.values()))
        state = {"opts": RenderOptions(), "cam": cam, "drag": None,
                 "length": prim.params["length"], "shells": min(prim.params["shell_count"], prim.layers)}

        def on_key(w, key, sc, action, mods):
            if action not in (glfw.PRESS, glfw.REPEAT):
                return
            o = state["opts"]
            if key == glfw.KEY_ESCAPE:
                glfw.set_window_should_close(w, True)
            elif key == glfw.KEY_UP:
                state["length"] *= 1.15
            elif key == glfw.KEY_DOWN:
                state["length"] /= 1.15
            elif key in (glfw.KEY_EQUAL, glfw.KEY_KP_ADD):
                state["shells"] = min(state["shells"] + 1, prim.layers)
            elif key in (glfw.KEY_MINUS, glfw.KEY_KP_SUBTRACT):
                state["shells"] = max(state["shells"] - 1, 1)
            elif key == glfw.KEY_F:
                state["opts"] = replace(o, fins=not o.fins)
            elif key == glfw.KEY_L:
                state["opts"] = replace(o, lod=not o.lod)

        def on_button(w, button, action, mods):
            state["drag"] = glfw.get_cursor_pos(w) if action == glfw.PRESS else None

        def on_move(w, x, y):
            if state["drag"] is not None:
                x0, y0 = state["drag"]
                state["cam"] = state["cam"].orbit(-(x - x0) * 0.4, (y - y0) * 0.4)
                state["drag"] = (x, y)

        def on_scroll(w, dx, dy):
            state["cam"] = state["cam"].dolly(0.9 ** dy)

        glfw.set_key_callback(win, on_key)
        glfw.set_mouse_button_callback(win, on_button)
        glfw.set_cursor_pos_callback(win, on_move)
        glfw.set_scroll_callback(win, on_scroll)
        start, end, tps = r.scene.time_range()
        animated = end > start
        frames = 0
        while not glfw.window_should_close(win) and (max_frames is None or frames < max_frames):
            w, h = glfw.get_framebuffer_size(win)
            ctx.screen.use()
            ctx.viewport = (0, 0, w, h)
            ctx.clear(0.045, 0.05, 0.06, 1.0, depth=1.0)
            opts = replace(state["opts"], fur_length=state["length"],
                           shells=None if state["opts"].lod else state["shells"])
            r.index.sync()
            if animated:   # play the stage's time range in real time
                tc = start + ((glfw.get_time() * tps) % max(end - start, 1e-9))
                r.set_time(tc)
                r.index.sync()
            drawn = r.delegate.render(state["cam"], (max(w, 1), max(h, 1)), opts, r.scene.time_seconds())
            n = drawn.get(prim.path, state["shells"])
            glfw.set_window_title(win, f"furpipe view  length {state['length']:.4g}  shells {n}"
                                       f"{' (LOD)' if opts.lod else ''}  fins {'on' if opts.fins else 'off'}")
            glfw.swap_buffers(win)
            glfw.poll_events()
            frames += 1
        return frames
    finally:
        glfw.terminate()


