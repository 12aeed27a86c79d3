"""Tiny URDFs written on the fly for the bad-input tests (shared by test_model and test_sim)."""

_LINK = '<link name="{name}"><inertial><mass value="1.0"/><origin xyz="0 0 0.1" rpy="0 0 0"/>' \
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'


def joint(name, kind, parent, child):
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>' if kind in ("revolute", "prismatic") else ""
    axis = '<axis xyz="0 0 1"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.2" rpy="0 0 0"/>{axis}{limit}</joint>')


def write_urdf(path, links, joints):
    text = '<?xml version="1.0"?><robot name="t">' + "".join(_LINK.format(name=n) for n in links) + "".join(joints) + "</robot>"
    path.write_text(text)
    return str(path)
