// Presents the rendered image: one triangle that covers the viewport (no vertex buffer).
out vec2 vUv;

void main()
{
    vec2 P = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    vUv = P;
    gl_Position = vec4(P * 2.0 - 1.0, 0.0, 1.0);
}
