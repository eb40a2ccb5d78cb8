#version 120
// A HUD rectangle: its text texture, or a flat colour.
uniform sampler2D u_tex;
uniform vec4 u_colour;       // used instead of the texture when u_textured == 0
uniform float u_textured;
varying vec2 v_uv;
void main() {
    gl_FragColor = u_textured > 0.5 ? texture2D(u_tex, v_uv) : u_colour;
}
