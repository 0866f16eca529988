// Headlight Lambert + Blinn–Phong; premultiplied alpha out.
in vec3 v_p_K;
in vec3 v_n_K;
flat in vec4 v_colour;

layout(location = 0) out vec4 o_colour;

void main() {
  vec3 n = normalize(v_n_K);
  vec3 l = normalize(-v_p_K);  // light at the camera
  float ndl = dot(n, l);
  if (ndl < 0.0) {  // seen from behind (open meshes, culling off): shade the other side
    n = -n;
    ndl = -ndl;
  }
  // With the light at the eye the half vector is the view vector.
  float spec = pow(ndl, 48.0);
  vec3 rgb = v_colour.rgb * (0.28 + 0.72 * ndl) + vec3(0.18 * spec);
  o_colour = vec4(min(rgb, vec3(1.0)) * v_colour.a, v_colour.a);
}
