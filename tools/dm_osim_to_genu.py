#!/usr/bin/env python3
"""Writes a genu model (TOML, to stdout) of the Knee Grand Challenge DM TKA from its OpenSim
model, for checking genu on real implant CAD by hand (docs/validation.md, "Real implant CAD").

    python3 tools/dm_osim_to_genu.py FOLDER [START_DEG] [LIGAMENT_PREFIXES] [LAW] > dm_tka.toml

FOLDER holds DM.osim and the binary STL meshes (femoral-component-contact.stl,
tibial-insert-contact.stl, femur.stl, tibia.stl; metres), e.g. the opensim-jam-org
jam-resources model knee_tka/grand_challenge/DM with its meshes renamed. The model refers
to the meshes where they are; nothing is copied. START_DEG: the first flexion angle
(default 5); LIGAMENT_PREFIXES: which Blankevoort strands to take (default every
tibiofemoral one: MCL,LCL,PCL,PFL,pMC,pCAP,ITB — the collaterals, the PCL, the popliteofibular
ligament, the posteromedial and posterior capsule and the iliotibial band, each with its via
points and its wrap obstacle; the patellar strands need the patella, which is not modelled);
LAW: the compartments' contact law, foundation (default: elastic foundation on the insert's
triangles, the thesis's §3.3 parameters: E 648 MPa, nu 0.46, h 10 mm; it flexes this knee
quasi-statically) or hertz (the thesis's §3.2 parameters; its one point per compartment stalls
the quasi-static solver on this CAD's coarse facets: run it with --solver dynamic). Either law
with the island guard: a step that tilts the tibia can bring a region of contact apart from the
one in contact, which the flood fill alone would miss.
Standard library only.
"""
import xml.etree.ElementTree as ET, math, struct, sys
import os
EXT=os.path.abspath(sys.argv[1]) if len(sys.argv)>1 else sys.exit(__doc__)
r=ET.parse(EXT+'/DM.osim').getroot()
def mm(A,B): return [[sum(A[i][k]*B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def mv(A,v): return [sum(A[i][k]*v[k] for k in range(3)) for i in range(3)]
def tr(A): return [[A[j][i] for j in range(3)] for i in range(3)]
def add(a,b): return [x+y for x,y in zip(a,b)]
def sub(a,b): return [x-y for x,y in zip(a,b)]
def Rx(a): c,s=math.cos(a),math.sin(a); return [[1,0,0],[0,c,-s],[0,s,c]]
def Ry(a): c,s=math.cos(a),math.sin(a); return [[c,0,s],[0,1,0],[-s,0,c]]
def Rz(a): c,s=math.cos(a),math.sin(a); return [[c,-s,0],[s,c,0],[0,0,1]]
def xyz_body(o): return mm(mm(Rx(o[0]),Ry(o[1])),Rz(o[2]))  # OpenSim frame-fixed x-y-z
def genu_rot(R):  # R = Rz(c) Ry(b) Rx(a) -> [a, b, c] deg
    b=-math.asin(max(-1,min(1,R[2][0]))); a=math.atan2(R[2][1],R[2][2]); c=math.atan2(R[1][0],R[0][0])
    return [math.degrees(a),math.degrees(b),math.degrees(c)]
def vec(s): return [float(x) for x in s.split()]
def frame(body, name):
    b=[x for x in r.iter('Body') if x.get('name')==body][0]
    f=[x for x in b.iter('PhysicalOffsetFrame') if x.get('name')==name][0]
    return [1e3*x for x in vec(f.findtext('translation'))], xyz_body(vec(f.findtext('orientation')))
t_fi,R_fi=frame('femur_r','femur_implant')
t_ti,R_ti=frame('tibia_r','tibia_implant')
knee=[j for j in r.iter('CustomJoint') if j.get('name')=='knee_r'][0]
fo=[f for f in knee.iter('PhysicalOffsetFrame') if f.get('name')=='femur_r_offset'][0]
t_fo=[1e3*x for x in vec(fo.findtext('translation'))]; R_fo=xyz_body(vec(fo.findtext('orientation')))
q={c.get('name'):float(c.findtext('default_value')) for c in knee.iter('Coordinate')}
flex0=float(sys.argv[2]) if len(sys.argv)>2 else 5.0
LIGS=(sys.argv[3] if len(sys.argv)>3 else 'MCL,LCL,PCL,PFL,pMC,pCAP,ITB').split(',')
LAW=sys.argv[4] if len(sys.argv)>4 else 'foundation'
if LAW not in ('hertz','foundation'): sys.exit(f'LAW must be hertz or foundation, not {LAW!r}')
q['knee_flex_r']=math.radians(flex0)
# rotation1 z (coef -1) flex, rotation2 x add, rotation3 y rot (body-fixed); translations in the parent
Rj=mm(mm(Rz(-q['knee_flex_r']),Rx(q['knee_add_r'])),Ry(q['knee_rot_r']))
tj=[1e3*q['knee_tx_r'],1e3*q['knee_ty_r'],1e3*q['knee_tz_r']]
# tibia_r in femur_r (world): X = X_fo * X_joint (tibia_r_offset is the identity)
R_t=mm(R_fo,Rj); t_t=add(t_fo,mv(R_fo,tj))
R_ins=mm(R_t,R_ti); t_ins=add(t_t,mv(R_t,t_ti))
def stl(path):
    d=open(path,'rb').read(); n=struct.unpack('<I',d[80:84])[0]; tris=[]
    for i in range(n):
        v=struct.unpack('<12f',d[84+50*i:84+50*i+48]); tris.append([[1e3*x for x in v[3:6]],[1e3*x for x in v[6:9]],[1e3*x for x in v[9:12]]])
    return tris
ins=stl(EXT+'/tibial-insert-contact.stl')
zs=[sum(p[2] for p in t)/3 for t in ins]; zmid=(min(zs)+max(zs))/2
# which side of the insert's own z is medial: z in the tibia frame (right knee: z lateral) < 0
def to_tib(p): return add(mv(R_ti,p),t_ti)
side_plus=[t for t in ins if sum(p[2] for p in t)/3>zmid]
zt=sum(to_tib([sum(p[k] for p in t)/3 for k in range(3)])[2] for t in side_plus)/len(side_plus)
medial_normal=[0,0,1] if zt<0 else [0,0,-1]
up=[tr(R_ti)[k][1] for k in range(3)]  # tibial y in the insert's frame
print('insert z mid %.2f mm; +z half at tibia z %.1f mm -> medial normal %s; tibial y in insert frame %s' % (zmid, zt, medial_normal, [round(x,3) for x in up]), file=sys.stderr)
def P(v): return '[%s]' % ', '.join('%.6f' % x for x in v)
shank=add(mv(R_t,[0,-250,0]),t_t); dummy=add(mv(R_t,[0,-300,0]),t_t)
origin=t_fo  # the JAM knee joint centre (femur_r_offset): on the flexion axis
rad=sub(dummy,origin); axis=[0,0,-1]
tan=[axis[1]*rad[2]-axis[2]*rad[1],axis[2]*rad[0]-axis[0]*rad[2],axis[0]*rad[1]-axis[1]*rad[0]]
phi=math.degrees(math.atan2(tan[1],tan[0]))
out=[]
out.append(f'''# Grand Challenge DM TKA (right knee), built from DM.osim (opensim-jam-org/jam-resources) for a
# hand check of genu on real implant CAD. World = the femur_r frame (mm): x anterior, y
# proximal, z lateral. Tibia placed by the knee_r joint at {flex0}° flexion with the model's
# default add/rot/translations; the strands {', '.join(LIGS)}* with the model's stiffness,
# slack lengths, via points and wrap obstacles (the pelvis's points in the femur's frame at the
# hip's default pose).
[model]
name = "dm_tka"
side = "right"
femur_frame = "femur_knee"
tibia_frame = "tibia"

[world]
gravity_m_s2 = [-9.81, 0.0, 0.0]
''')
def body(name, fields, pose=None, note=''):
    """A [[body]] block: its fields (TOML lines) and, if given, its pose (t, R) at assembly."""
    lines = ['[[body]]', f'name = "{name}"' + (f'  # {note}' if note else '')] + fields
    if pose is not None:
        lines.append(f'position_mm = {P(pose[0])}')
        if pose[1] is not None:
            lines.append(f'rotation_deg = {P(genu_rot(pose[1]))}')
    return '\n'.join(lines) + '\n'
def stl_body(name, file, pose=None, fixed=False):
    """A body drawn (no mass of its own) from one of the folder's STL meshes (metres)."""
    return body(name, (['motion = "fixed"'] if fixed else []) + [f'mesh = "{EXT}/{file}"', 'mesh_unit = "m"', 'visual = true'], pose)
def weld(name, parent, child):
    return f'[[joint]]\nname = "{name}"\ntype = "fixed"\nparent = "{parent}"\nchild = "{child}"\n'
out.append(stl_body('femur', 'femur.stl', fixed=True))
out.append(body('femur_knee', ['motion = "fixed"', 'ellipsoid_mm = [2.0, 2.0, 2.0]', 'visual = true'], (t_fo, None), "the femoral reference frame: femur_r's axes at the knee joint centre"))
out.append(stl_body('femoral_component', 'femoral-component-contact.stl', (t_fi, R_fi), fixed=True))
out.append(stl_body('tibia', 'tibia.stl', (t_t, R_t)))
out.append(stl_body('insert', 'tibial-insert-contact.stl', (t_ins, R_ins)))
out.append(body('tray', ['ellipsoid_mm = [1.0, 1.0, 1.0]', 'visual = true'], (t_ins, R_ins), "the tray/insert interface (the insert frame's origin), for implant variations"))
out.append(body('shank', ['ellipsoid_mm = [45.0, 200.0, 45.0]', 'mass_kg = 4.07'], (shank, R_t)))
out.append(body('dummy', ['ellipsoid_mm = [5.0, 5.0, 5.0]', 'density_kg_m3 = 1000'], (dummy, R_t)))
for name, parent, child in [('component_on_femur', 'femur', 'femoral_component'), ('insert_on_tibia', 'tibia', 'insert'), ('tray_on_tibia', 'tibia', 'tray'), ('shank_on_tibia', 'tibia', 'shank')]:
    out.append(weld(name, parent, child))
out.append(f'''[[joint]]
name = "flexion_drive"
type = "revolute"
parent = "ground"
child = "dummy"
origin_mm = {P(origin)}
axis = [0.0, 0.0, -1.0]
drive = {{ profile = "quintic", from_deg = {flex0}, to_deg = 110.0, start_s = 0.5, end_s = 10.5 }}

[[bushing]]
name = "motion_agent"
body1 = "dummy"
body2 = "tibia"
origin_mm = {P(dummy)}
rotation_deg = [0.0, 0.0, {phi:.6f}]
stiffness_n_per_mm = [5.0, 0.0, 0.0]
damping_ns_per_mm = [0.3, 0.0, 0.0]
''')
for name,sign in [('medial',1),('lateral',-1)]:
    n=[sign*x for x in medial_normal]
    out.append(f'''[[contact]]
name = "{name}"
law = "{LAW}"
sampled = "insert"
sampled_side = {{ point_mm = [0.0, 0.0, {zmid:.4f}], normal = {P(n)} }}
target = "femoral_component"
sample_direction = {P(up)}
''' + ('''stiffness_n_per_mm_e = 72800.0
exponent = 2.5
max_damping_ns_per_mm = 966.0
damping_ramp_mm = 0.01
''' if LAW == 'hertz' else '''modulus_mpa = 648.0
poisson = 0.46
layer_thickness_mm = 10.0
''') + '''island_guard = true
friction = { static = 0.03, dynamic = 0.01 }
''')
# the hip at its default pose puts the pelvis's points in the femur's frame (femur_r = world)
hip=[j for j in r.iter('CustomJoint') if j.get('name')=='hip_r'][0]
assert all(abs(float(c.findtext('default_value')))<1e-12 for c in hip.iter('Coordinate')), 'hip_r not at zero'
hip_po=[f for f in hip.iter('PhysicalOffsetFrame') if f.get('name')=='pelvis_offset'][0]
assert all(abs(x)<1e-12 for x in vec(hip_po.findtext('orientation')))
t_pelvis=[-1e3*x for x in vec(hip_po.findtext('translation'))]
def attach(frame, loc):
    """A path point as genu's {body, point_mm}: femur_r and tibia_r as they are, the pelvis's in the femur."""
    p=[1e3*x for x in loc]
    if frame=='femur_r': return 'femur', p
    if frame=='tibia_r': return 'tibia', p
    if frame=='pelvis': return 'femur', add(p,t_pelvis)
    sys.exit(f'a path point on {frame}: not supported')
def to_femur(bodyname, p):
    return p if bodyname=='femur' else add(mv(R_t,p),t_t)
wraps={}
for b in r.iter('Body'):
    for w in list(b.iter('WrapCylinder'))+list(b.iter('WrapEllipsoid')):
        wraps[w.get('name')]=(b.get('name'),w)
def wrap_toml(name, a, b):
    """The obstacle `name` as genu's wrap table for the segment from a to b ((body, point_mm) each)."""
    bname,w=wraps[name]
    body={'femur_r':'femur','tibia_r':'tibia'}[bname]
    c=[1e3*x for x in vec(w.findtext('translation'))]; R=xyz_body(vec(w.findtext('xyz_body_rotation')))
    if w.findtext('quadrant').strip()!='all': sys.exit(f'{name}: only quadrant "all" is converted')
    if w.tag=='WrapEllipsoid':
        ax=[1e3*x for x in vec(w.findtext('dimensions'))]
        return f'{{ body = "{body}", shape = "ellipsoid", centre_mm = {P(c)}, semi_axes_mm = {P(ax)}, rotation_deg = {P(genu_rot(R))} }}'
    # a cylinder along its own z; "all" quadrants: the shorter way round, from a to b at assembly
    u=[R[k][2] for k in range(3)]
    cf=to_femur(body,c); uf=u if body=='femur' else mv(R_t,u)
    pa=sub(to_femur(*a),cf); pb=sub(to_femur(*b),cf)
    cr=[pa[1]*pb[2]-pa[2]*pb[1],pa[2]*pb[0]-pa[0]*pb[2],pa[0]*pb[1]-pa[1]*pb[0]]
    sense='+axis' if sum(x*y for x,y in zip(cr,uf))>0 else '-axis'
    return f'{{ body = "{body}", centre_mm = {P(c)}, axis = {P(u)}, radius_mm = {1e3*float(w.findtext("radius")):.6f}, sense = "{sense}" }}'
for l in r.iter('Blankevoort1991Ligament'):
    nm=l.get('name')
    if not any(nm.startswith(x) for x in LIGS): continue
    pts=[(p.findtext('socket_parent_frame').split('/')[-1], vec(p.findtext('location'))) for p in l.iter('PathPoint')]
    if not all(f.endswith('_r') or f=='pelvis' for f,_ in pts): continue
    at=[attach(f,x) for f,x in pts]
    ws=[w.findtext('wrap_object') for w in l.iter('PathWrap')]
    if len(ws)>1: sys.exit(f'{nm}: more than one wrap object')
    # genu wraps the last segment; OpenSim picks the one the obstacle meets
    if ws and len(at)>2: sys.exit(f'{nm}: a wrapped path of more than one segment is not converted')
    via=''
    if len(at)>2:
        via='via = [' + ', '.join(f'{{ body = "{b}", point_mm = {P(p)} }}' for b,p in at[1:-1]) + ']\n'
    wrap=f'wrap = {wrap_toml(ws[0], at[-2], at[-1])}\n' if ws else ''
    out.append(f'''[[ligament]]
name = "{nm}"
stiffness_n_per_strain = {float(l.findtext('linear_stiffness'))}
origin = {{ body = "{at[0][0]}", point_mm = {P(at[0][1])} }}
insertion = {{ body = "{at[-1][0]}", point_mm = {P(at[-1][1])} }}
{via}{wrap}zero_load_length_mm = {1e3*float(l.findtext('slack_length')):.6f}
''')
out.append(f'''[implant]
tray = "tray"
inserts = ["insert"]
tray_centre_mm = {P(t_ins)}
tray_normal = {P(mv(R_t,[0,1,0]))}
anterior = {P(mv(R_t,[1,0,0]))}
''')
out.append(f'''[scenario]
kind = "passive_flexion"
drive_joint = "flexion_drive"
start_deg = {flex0}
end_deg = 110.0
step_deg = 1.0
''')
print('\n'.join(out))
