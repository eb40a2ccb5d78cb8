#version 120
// Lit like the character (the lighting of lit.frag: wrapped sun, hemisphere ambient, floor
// occlusion, a weaker highlight on flat faces), with a cut-away: whatever stands between the
// eye and the character, within u_cut metres of the line of sight, is not drawn, so walls
// and furniture never hide it (back faces are culled, so the hole shows what is behind).
uniform vec3 u_eye;
uniform vec3 u_fwd;
uniform vec2 u_fog;
uniform vec3 u_sun_dir;
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;
uniform vec3 u_ground_col;
uniform vec3 u_fog_col;
uniform vec3 u_focus;    // the character's root
uniform float u_cut;     // cut-away radius, metres (0: none)
varying vec3 v_world;
varying vec3 v_normal;
varying vec3 v_col;
void main() {
    vec3 rel = v_world - u_eye;
    vec3 sight = u_focus - u_eye;
    float reach = length(sight);
    if (u_cut > 0.0 && reach > 1e-3) {
        vec3 dir = sight / reach;
        float along = dot(rel, dir);
        if (along > 0.0 && along < reach - 0.4 && length(rel - along * dir) < u_cut) {
            discard;
        }
    }
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-rel);
    float ndl = dot(N, u_sun_dir);
    float wrap = max((ndl + 0.35) * (1.0 / 1.35), 0.0);
    vec3 hemi = mix(u_ground_col, u_sky_col, 0.5 + 0.5 * N.y);
    float ao = mix(0.45, 1.0, clamp(v_world.y * (1.0 / 0.45), 0.0, 1.0));
    float sh = max(dot(N, normalize(u_sun_dir + V)), 0.0);
    sh *= sh; sh *= sh; sh *= sh; sh *= sh; sh *= sh;       // ^32
    float spec = ndl > 0.0 ? 0.12 * sh : 0.0;
    vec3 lin = v_col * (hemi * (0.55 * ao) + u_sun_col * (0.95 * wrap)) + u_sun_col * spec;
    float fog = smoothstep(u_fog.x, u_fog.y, dot(rel, u_fwd));
    gl_FragColor = vec4(mix(sqrt(lin), u_fog_col, fog), 1.0);
}
