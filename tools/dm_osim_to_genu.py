#!/usr/bin/env python3
"""Writes a genu model (TOML, to stdout) of the Knee Grand Challenge DM TKA from its OpenSim
model, for checking genu on real implant CAD by hand (docs/validation.md, "Real implant CAD").

    python3 tools/dm_osim_to_genu.py FOLDER [START_DEG] [LIGAMENT_PREFIXES] [LAW] > dm_tka.toml

FOLDER holds DM.osim and the binary STL meshes (femoral-component-contact.stl,
tibial-insert-contact.stl, femur.stl, tibia.stl; metres), e.g. the opensim-jam-org
jam-resources model knee_tka/grand_challenge/DM with its meshes renamed. The model refers
to the meshes where they are; nothing is copied. START_DEG: the first flexion angle
(default 5); LIGAMENT_PREFIXES: which Blankevoort strands to take (default MCL,LCL,PCL);
LAW: the compartments' contact law, foundation (default: elastic foundation on the insert's
triangles, the thesis's §3.3 parameters: E 648 MPa, nu 0.46, h 10 mm; it flexes this knee
quasi-statically) or hertz (the thesis's §3.2 parameters; its one point per compartment
stalls the quasi-static solver on this CAD's coarse facets: run it with --solver dynamic).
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
LIGS=(sys.argv[3] if len(sys.argv)>3 else 'MCL,LCL,PCL').split(',')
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
# default add/rot/translations; the strands {', '.join(LIGS)}* with the model's stiffness
# and slack lengths, straight (the MCLs' wrap cylinder left out).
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
''') + '''friction = { static = 0.03, dynamic = 0.01 }
''')
for l in r.iter('Blankevoort1991Ligament'):
    nm=l.get('name')
    if not any(nm.startswith(x) for x in LIGS): continue
    pts=[(p.findtext('socket_parent_frame'), vec(p.findtext('location'))) for p in l.iter('PathPoint')]
    if not all(f.endswith('_r') for f,_ in pts): continue
    (f0,a),(f1,b)=pts
    assert f0.endswith('femur_r') and f1.endswith('tibia_r')
    out.append(f'''[[ligament]]
name = "{nm}"
stiffness_n_per_strain = {float(l.findtext('linear_stiffness'))}
origin = {{ body = "femur", point_mm = {P([1e3*x for x in a])} }}
insertion = {{ body = "tibia", point_mm = {P([1e3*x for x in b])} }}
zero_load_length_mm = {1e3*float(l.findtext('slack_length')):.6f}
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
