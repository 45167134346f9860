# The arm scenario's scene (Drake model directives). World frame: at the iiwa's base, z up;
# the board lies on the table in front of the arm, its y axis pointing away from it.
# Board top at z = 0.45 m (the table stands 0.43 m above the arm's base), its near edge
# 0.18 m and its far corners 0.72 m in front of the base. With the bar's bottom edge level
# and along the bar, and the tool pitched about that edge by at most 0.5 rad, every point
# of the board is reachable at push height and 5 cm above (docs/decisions.md: a vertical
# tool alone leaves no margin for a 0.5 m board with this arm).
directives:
- add_model:
    name: pedestal
    file: package://pile_drake/pedestal.sdf
- add_weld:
    parent: world
    child: pedestal::pedestal
- add_model:
    name: iiwa
    file: package://pile_drake/iiwa14/iiwa14_primitive.urdf
- add_weld:
    parent: world
    child: iiwa::iiwa_link_0
- add_model:
    name: pusher_tool
    file: package://pile_drake/pusher_tool.urdf
- add_weld:
    parent: iiwa::iiwa_link_ee
    child: pusher_tool::pusher_tool_base
- add_model:
    name: table
    file: package://pile_drake/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0, 0.48, 0.43]
- add_model:
    name: cutting_board
    file: package://pile_drake/cutting_board.sdf
- add_weld:
    parent: table::table_top
    child: cutting_board::board
    X_PC:
      translation: [0, -0.05, 0.02]
