#version 120
// One big quad shaded per pixel; every operation here runs for every floor pixel on the
// CPU under llvmpipe, so it is kept to the checker and the fog. Per-pixel fog on one quad
// is cheaper there than per-vertex fog on a tessellated floor, whose triangle setup costs
// more than the arithmetic it saves.
uniform vec3 u_light;
uniform vec3 u_dark;
uniform vec3 u_fog_col;
uniform vec2 u_fog;
uniform float u_tile;
varying vec2 v_xz;
void main() {
    vec2 p = v_xz / u_tile;
    // Box-filtered checker: the pixel footprint (fwidth) is integrated exactly, so far tiles
    // average to grey instead of aliasing into moire.
    vec2 w = max(fwidth(p), vec2(1e-4));
    vec2 i = 2.0 * (abs(fract((p - 0.5 * w) * 0.5) - 0.5)
                  - abs(fract((p + 0.5 * w) * 0.5) - 0.5)) / w;
    vec3 col = mix(u_dark, u_light, 0.5 - 0.5 * i.x * i.y);
    // Fog by view depth (1 / w of the fragment), the same measure the other shaders use.
    float fog = smoothstep(u_fog.x, u_fog.y, 1.0 / gl_FragCoord.w);
    gl_FragColor = vec4(mix(col, u_fog_col, fog), 1.0);
}
