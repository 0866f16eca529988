uniform int u_points;  // 1 when drawing joints (round points), 0 for bones
in vec4 v_colour;
layout(location = 0) out vec4 o_colour;
void main() {
  if (u_points == 1 && length(gl_PointCoord - vec2(0.5)) > 0.5) discard;
  o_colour = vec4(v_colour.rgb * v_colour.a, v_colour.a);
}
