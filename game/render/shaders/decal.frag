#version 120
// Shapes each decal's alpha by its mode (game.render.meshes MODE_*), antialiased with
// fwidth.
uniform vec3 u_fog_col;
uniform float u_dash;
varying vec4 v_col;
varying vec3 v_uvm;
varying float v_fog;
float edge(float d, float w) {      // 1 inside, 0 outside, antialiased over ~1.5 px
    return clamp((1.0 - d) / max(1.5 * w, 1e-5), 0.0, 1.0);
}
void main() {
    float mode = floor(v_uvm.z + 0.5);
    float a = v_col.a;
    vec3 col = v_col.rgb;
    if (mode == 1.0 || mode == 2.0) {          // ribbon: soft side edges
        a *= edge(abs(v_uvm.y), fwidth(v_uvm.y));
        if (mode == 2.0) {                     // dashes along the arc length
            float s = fract(v_uvm.x / u_dash);
            float fw = max(fwidth(v_uvm.x / u_dash), 1e-4);
            a *= clamp((0.55 - s) / fw, 0.0, 1.0) * clamp(s / fw, 0.0, 1.0);
        }
    } else if (mode == 3.0) {                  // blob: smooth radial falloff
        float r = length(v_uvm.xy);
        a *= 1.0 - smoothstep(0.15, 1.0, r);
    } else if (mode == 4.0) {                  // ring: soft inner and outer edges
        float w = fwidth(v_uvm.y);
        a *= edge(abs(v_uvm.y - 0.5) * 2.0, 2.0 * w);
    }
    if (mode == 0.0) {
        gl_FragColor = vec4(mix(col, u_fog_col, v_fog), a);
    } else {
        gl_FragColor = vec4(col, a * (1.0 - v_fog));   // floor decals fade out, not to grey
    }
}
