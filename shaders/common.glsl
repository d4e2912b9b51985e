// Shared by the programs (each includes this file by name): guarded math and
// Heidrich-Seidel strand lighting. Every normalize, sqrt, pow and division is guarded so no
// NaN or Inf can reach the framebuffer.

vec3 safe_normalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    return l2 > 1e-20 ? v * inversesqrt(l2) : fallback;
}

float safe_sqrt(float x) { return sqrt(max(x, 0.0)); }

// x (0 to 1) to the specular exponent: pow with the uniform; or, where the program fixes the
// exponent (FUR_SPEC_EXPONENT: a whole number, 8 bits), by squaring: its products alone (6 for
// 40; the squarings past its top bit are dead code), where llvmpipe's pow is a log and an exp
// polynomial.
float spec_power(float x, float exponent) {
#ifdef FUR_SPEC_EXPONENT
    float r = 1.0;
#if (FUR_SPEC_EXPONENT & 1) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 2) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 4) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 8) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 16) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 32) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 64) != 0
    r *= x;
#endif
    x *= x;
#if (FUR_SPEC_EXPONENT & 128) != 0
    r *= x;
#endif
    return r;
#else
    return pow(x, max(exponent, 1.0));
#endif
}

// Heidrich & Seidel 1999: a strand with unit tangent t lit from l, seen from v.
// Diffuse: sin(t, l). Specular: cos(beta - alpha) ^ exponent, from the cosines with t.
vec2 strand_lighting(vec3 t, vec3 l, vec3 v, float exponent) {
    float lt = clamp(dot(l, t), -1.0, 1.0);
    float vt = clamp(dot(v, t), -1.0, 1.0);
    float sl = safe_sqrt(1.0 - lt * lt);
    float sv = safe_sqrt(1.0 - vt * vt);
    float spec = spec_power(clamp(sl * sv - lt * vt, 0.0, 1.0), exponent);
    return vec2(sl, spec);
}

// The albedo (scene-linear rgb, a = density) of an asset whose albedo does not vary: programs
// compiled without FUR_ALBEDO_MAP read this in place of every albedo fetch.
uniform vec4 u_albedo_value;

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

// Motion: gravity and wind bend each hair along an arc (Isidoro & Mitchell's "animate the fur by
// perturbing the normals"). The same function places shells and fins, so fins stay attached.
// The CPU mirror is furpipe.motion.fur_offset (tests compare the two).
uniform vec3 u_gravity;       // world; |g| = bend angle (radians) at the tip of a hair across it
uniform vec3 u_wind;          // world; likewise, before gusts
uniform float u_gust;         // 0 steady .. 1 gusts from calm to twice the wind
uniform float u_wind_freq;    // gusts per second
uniform float u_wind_scale;   // 1 / gust wavelength, per stage unit (object space)
uniform float u_time;         // seconds

const float MAX_BEND = 1.5;   // radians at the tip: hairs never fold past 86 degrees

// The bend across a hair: gravity and wind (resisted by stiffness) plus the comb, the hair's
// groomed lean (world space, length = radians at the tip); only the part across the hair bends it.
vec3 fur_bend(vec3 n, vec3 object_pos, float stiffness, vec3 comb) {
    float phase = 6.2831853 * (u_wind_freq * u_time + dot(object_pos, vec3(0.37, 0.71, 0.53)) * u_wind_scale);
    vec3 b = (u_gravity + u_wind * (1.0 + u_gust * sin(phase))) * clamp(1.0 - stiffness, 0.0, 1.0) + comb;
    return b - n * dot(b, n);
}

// A comb from object space to world: the model's rotation, its length (the angle) kept.
vec3 world_comb(mat3 model, vec3 comb) {
    return length(comb) * safe_normalize(model * comb, vec3(0.0));
}

// Offset from a hair's root to its point at height h (0 root .. 1 tip): arc length len * h,
// bending by bp (fur_bend) at the tip.
vec3 fur_offset(vec3 n, float h, float len, vec3 bp) {
    float lb = length(bp);
    float k = min(lb, MAX_BEND);
    vec3 t = lb > 1e-8 ? bp / lb : vec3(0.0);
    float kh = k * h;
    // a = sin(kh) / k, c = (1 - cos(kh)) / k; their series near k = 0 (no division by ~0)
    float a = k < 1e-3 ? h - k * k * h * h * h / 6.0 : sin(kh) / k;
    float c = k < 1e-3 ? 0.5 * k * h * h : (1.0 - cos(kh)) / k;
    return len * (n * a + t * c);
}

// The bend a program without FUR_BEND gives (no comb, gravity or wind): none, and the inputs
// (stiffness, comb, the motion uniforms) are dropped with fur_bend.
#ifdef FUR_BEND
#define FUR_BEND_AT(n, object_pos, stiffness, model, comb) fur_bend(n, object_pos, stiffness, world_comb(model, comb))
#else
#define FUR_BEND_AT(n, object_pos, stiffness, model, comb) vec3(0.0)
#endif

// The hair's direction at height h on that arc (for the tangent frame of bent shells).
vec3 fur_bend_dir(vec3 n, float h, vec3 bp) {
    float lb = length(bp);
    float kh = min(lb, MAX_BEND) * h;
    vec3 t = lb > 1e-8 ? bp / lb : vec3(0.0);
    return n * cos(kh) + t * sin(kh);
}
