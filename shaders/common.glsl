// Shared by the programs (each includes this file by name): guarded math and
// Heidrich-Seidel strand lighting. Every normalize, sqrt, pow and division is guarded so no
// NaN or Inf can reach the framebuffer.

vec3 safe_normalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    return l2 > 1e-20 ? v * inversesqrt(l2) : fallback;
}

float safe_sqrt(float x) { return sqrt(max(x, 0.0)); }

// Heidrich & Seidel 1999: a strand with unit tangent t lit from l, seen from v.
// Diffuse: sin(t, l). Specular: cos(beta - alpha) ^ exponent, from the cosines with t.
vec2 strand_lighting(vec3 t, vec3 l, vec3 v, float exponent) {
    float lt = clamp(dot(l, t), -1.0, 1.0);
    float vt = clamp(dot(v, t), -1.0, 1.0);
    float sl = safe_sqrt(1.0 - lt * lt);
    float sv = safe_sqrt(1.0 - vt * vt);
    float spec = pow(clamp(sl * sv - lt * vt, 0.0, 1.0), max(exponent, 1.0));
    return vec2(sl, spec);
}

uniform vec3 u_key_dir;     // unit, towards the key light, world space
uniform vec3 u_key_color;   // scene-linear
uniform vec3 u_fill_dir;
uniform vec3 u_fill_color;
uniform vec3 u_ambient;

vec3 shade_strand(vec3 albedo, vec3 t, vec3 v, float exponent, float occlusion) {
    vec2 k = strand_lighting(t, u_key_dir, v, exponent);
    vec2 f = strand_lighting(t, u_fill_dir, v, exponent);
    vec3 diffuse = albedo * (u_ambient + u_key_color * k.x + u_fill_color * f.x);
    vec3 spec = 0.08 * (u_key_color * k.y + u_fill_color * f.y);
    return (diffuse + spec) * occlusion;
}
