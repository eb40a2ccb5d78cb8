#version 120
// The sky band: a screen grid from the top of the screen down to u_bottom, coloured per
// vertex from the view direction through it (zenith-to-horizon gradient).
attribute vec2 a_st;     // (0, 0) top-left .. (1, 1) just below the horizon
uniform mat4 u_inv_vp;   // inverse of projection @ rotation-only view
uniform float u_bottom;  // NDC y of the grid's lower edge
uniform vec3 u_zenith;
uniform vec3 u_horizon;
varying vec3 v_col;
void main() {
    vec2 ndc = vec2(a_st.x * 2.0 - 1.0, mix(1.0, u_bottom, a_st.y));
    vec4 far = u_inv_vp * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w);
    v_col = mix(u_horizon, u_zenith, pow(clamp(dir.y, 0.0, 1.0), 0.55));
    gl_Position = vec4(ndc, 0.0, 1.0);
}
