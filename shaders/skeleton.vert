// Tracked skeleton: joints as round points, bones as lines (camera space D in, m).
uniform mat4 u_X_KD;
uniform mat4 u_projection;
uniform float u_point_size;  // px
layout(location = 0) in vec3 a_p_D;
layout(location = 1) in vec4 a_colour;
out vec4 v_colour;
void main() {
  v_colour = a_colour;
  gl_Position = u_projection * (u_X_KD * vec4(a_p_D, 1.0));
  gl_PointSize = u_point_size;
}
