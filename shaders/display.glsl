// The browser viewer's last pass: the frame (scene-linear, premultiplied) over the background,
// then the preview's OCIO sRGB display view, baked into a 3D LUT over a log2 shaper. The
// desktop preview applies the same view with OCIO on the CPU (furpipe.preview.render).

#if defined VERTEX_SHADER
void main() {
    // one triangle over the whole viewport, no vertex data
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_frame;      // the frame, same size as the viewport
uniform sampler3D u_lut;        // display values at the shaper's grid
uniform vec3 u_background;      // scene-linear
uniform vec2 u_shaper;          // log2 range (lo, hi) of the LUT's scene-linear domain
uniform float u_lut_size;       // grid points per edge
out vec4 f_color;
void main() {
    vec4 c = texelFetch(u_frame, ivec2(gl_FragCoord.xy), 0);
    vec3 rgb = max(c.rgb + u_background * (1.0 - clamp(c.a, 0.0, 1.0)), vec3(0.0));
    float lo = u_shaper.x;
    float span = max(u_shaper.y - u_shaper.x, 1e-6);
    vec3 s = clamp((log2(rgb + exp2(lo)) - lo) / span, 0.0, 1.0);
    float n = max(u_lut_size, 2.0);
    f_color = vec4(texture(u_lut, s * ((n - 1.0) / n) + 0.5 / n).rgb, 1.0);
}
#endif
