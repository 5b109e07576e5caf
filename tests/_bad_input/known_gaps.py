"""Cases the bad-input harness knows to get through (issue 13 follow-up), written by _bad_input/gaps.py.

Each entry is (public name, argument, corruption) -> what the call did instead of raising a handdyn error that names
the argument. The harness skips these and fails on any other; fix the library, then delete the line.
"""

KNOWN_GAPS: dict[tuple[str, str, str], str] = {
    ('constrained.ConstrainedSystem', 'k', 'zero'):
        'accepted silently',
    ('constrained.ConstrainedSystem', 'n', 'zero'):
        'accepted silently',
    ('constrained.ReducedSystem', 'bias', 'not_callable'):
        'accepted silently',
    ('constrained.ReducedSystem', 'independent', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('constrained.ReducedSystem', 'independent', 'empty'):
        'accepted silently',
    ('constrained.ReducedSystem', 'independent', 'inf'):
        'raw builtins.OverflowError: cannot convert float infinity to integer',
    ('constrained.ReducedSystem', 'independent', 'nan'):
        'raw builtins.ValueError: cannot convert float NaN to integer',
    ('constrained.ReducedSystem', 'independent', 'object'):
        'accepted silently',
    ('constrained.ReducedSystem', 'independent', 'shape'):
        'accepted silently',
    ('constrained.ReducedSystem', 'independent', 'text'):
        "raw builtins.ValueError: invalid literal for int() with base 10: np.str_('a')",
    ('constrained.ReducedSystem', 'mass', 'not_callable'):
        'accepted silently',
    ('constrained.ReducedSystem', 'n', 'fractional'):
        'accepted silently',
    ('constrained.ReducedSystem', 'n', 'negative'):
        "InputError does not name 'n': independent: expected distinct indices in [0, -4), got (0, 2)",
    ('constrained.ReducedSystem', 'n', 'text'):
        "raw builtins.TypeError: '>=' not supported between instances of 'int' and 'str'",
    ('constrained.ReducedSystem', 'n', 'zero'):
        "InputError does not name 'n': independent: expected distinct indices in [0, 0), got (0, 2)",
    ('constrained.ReducedSystem', 'velocity_map', 'not_callable'):
        'accepted silently',
    ('constrained.integrate', 'y0', 'empty'):
        'accepted silently',
    ('constrained.integrate', 'y0', 'shape'):
        'accepted silently',
    ('constrained.mechanical_energy', 'system', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'energy'",
    ('constrained.mechanical_energy', 'system', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'energy'",
    ('constrained.reduce_system', 'independent', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('constrained.reduce_system', 'independent', 'inf'):
        'raw builtins.OverflowError: cannot convert float infinity to integer',
    ('constrained.reduce_system', 'independent', 'nan'):
        'raw builtins.ValueError: cannot convert float NaN to integer',
    ('constrained.reduce_system', 'independent', 'object'):
        'accepted silently',
    ('constrained.reduce_system', 'independent', 'text'):
        "raw builtins.ValueError: invalid literal for int() with base 10: np.str_('a')",
    ('constrained.reduced_accelerations', 'dq1', 'inf'):
        "InputError does not name 'dq1': constraint_dot(q, dq): expected finite values, got NaN or inf",
    ('constrained.reduced_accelerations', 'dq1', 'nan'):
        "InputError does not name 'dq1': constraint_dot(q, dq): expected finite values, got NaN or inf",
    ('constrained.reduced_accelerations', 'q', 'inf'):
        'accepted silently',
    ('constrained.reduced_accelerations', 'q', 'nan'):
        'accepted silently',
    ('control.GraspController', 'margin', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('control.GraspController', 'margin', 'text'):
        "raw builtins.ValueError: could not convert string to float: 'one'",
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'complex'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'inf'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'nan'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'negative'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'text'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kp', 'zero'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'complex'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'inf'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'nan'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'negative'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'text'):
        'accepted silently',
    ('control.hierarchy.ComputedTorqueLaw', 'Kv', 'zero'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'complex'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'inf'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'nan'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'negative'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'text'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kp', 'zero'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'complex'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'inf'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'nan'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'negative'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'text'):
        'accepted silently',
    ('control.hierarchy.PDGravityLaw', 'Kv', 'zero'):
        'accepted silently',
    ('grasp.Contact', 'g_oc', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('grasp.WarmConeQP', 'contacts', 'not_sequence'):
        "raw builtins.TypeError: object of type 'Opaque' has no len()",
    ('grasp.WarmConeQP', 'contacts', 'wrong_item'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'cone'",
    ('grasp.WarmConeQP', 'row_offsets', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('grasp.WarmConeQP', 'row_offsets', 'empty'):
        'raw builtins.IndexError: index 0 is out of bounds for axis 0 with size 0',
    ('grasp.WarmConeQP', 'row_offsets', 'inf'):
        'raw builtins.OverflowError: cannot convert float infinity to integer',
    ('grasp.WarmConeQP', 'row_offsets', 'nan'):
        'raw builtins.ValueError: cannot convert float NaN to integer',
    ('grasp.WarmConeQP', 'row_offsets', 'object'):
        "raw builtins.TypeError: expected a sequence of integers or a single integer, got '12.0'",
    ('grasp.WarmConeQP', 'row_offsets', 'shape'):
        "raw builtins.TypeError: expected a sequence of integers or a single integer, got 'np.float64(0.0)'",
    ('grasp.WarmConeQP', 'row_offsets', 'text'):
        'raw builtins.TypeError: can only concatenate str (not "int") to str',
    ('grasp.controllable_internal_forces', 'G', 'shape'):
        "ShapeError does not name 'G': J_h: expected shape (9, n), got (8, 8)",
    ('grasp.grasp_map', 'contacts', 'not_sequence'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'Opaque'",
    ('grasp.grasp_properties', 'G', 'shape'):
        "ShapeError does not name 'G': J_h: expected shape (9, n), got (8, 8)",
    ('hand.hybrid_torques', 'force', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('hand.hybrid_torques', 'force', 'inf'):
        'accepted silently',
    ('hand.hybrid_torques', 'force', 'nan'):
        'returned NaN',
    ('hand.hybrid_torques', 'force', 'text'):
        'accepted silently',
    ('hand.simulate_grasp', 'torques', 'inf'):
        "InputError does not name 'torques': theta, dtheta, Vb_po, tau: expected finite values, got NaN or in",
    ('hand.simulate_grasp', 'torques', 'nan'):
        "InputError does not name 'torques': theta, dtheta, Vb_po, tau: expected finite values, got NaN or in",
    ('hand.split_contact_forces', 'f', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in matmul',
    ('hand.split_contact_forces', 'f', 'nan'):
        'returned NaN',
    ('hand.squeeze_forces', 'squeeze', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('hand.squeeze_forces', 'squeeze', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in subtract',
    ('hand.squeeze_forces', 'squeeze', 'nan'):
        "InputError does not name 'squeeze': W: expected finite values, got NaN or inf",
    ('hand.squeeze_forces', 'squeeze', 'text'):
        'accepted silently',
    ('hand.squeeze_forces', 'twist', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('hand.squeeze_forces', 'twist', 'inf'):
        "InputError does not name 'twist': W: expected finite values, got NaN or inf",
    ('hand.squeeze_forces', 'twist', 'nan'):
        "InputError does not name 'twist': W: expected finite values, got NaN or inf",
    ('hand.squeeze_forces', 'twist', 'text'):
        'accepted silently',
    ('lie.lift_se2_twist', 'V', 'inf'):
        'accepted silently',
    ('lie.lift_se2_twist', 'V', 'nan'):
        'returned NaN',
    ('lie.revolute_twist', 'point', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('lie.revolute_twist', 'point', 'nan'):
        'returned NaN',
    ('mujoco.BoxFingertips', 'half_extents', 'shape'):
        'accepted silently',
    ('mujoco.SlipMeter', 'plant', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'k'",
    ('mujoco.SlipMeter', 'plant', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'k'",
    ('mujoco.SphereFingertips', 'radii', 'empty'):
        "InputError does not name 'radii': k: expected the number of fingers (>= 1), got 0",
    ('mujoco.SphereFingertips', 'radii', 'shape'):
        'accepted silently',
    ('mujoco.SphereFingertips.frames', 'fingers', 'none'):
        "InputError does not name 'fingers': chain: expected a handdyn.Chain or ChainSet, got NoneType",
    ('mujoco.SphereFingertips.frames', 'fingers', 'wrong_object'):
        "InputError does not name 'fingers': chain: expected a handdyn.Chain or ChainSet, got Opaque",
    ('mujoco.mjcf_hand', 'fingers', 'none'):
        "raw builtins.TypeError: 'NoneType' object is not iterable",
    ('mujoco.mjcf_hand', 'fingers', 'wrong_object'):
        "raw builtins.TypeError: 'Opaque' object is not iterable",
    ('mujoco.mujoco_plant', 'fingers', 'none'):
        "raw builtins.TypeError: 'NoneType' object is not iterable",
    ('mujoco.mujoco_plant', 'fingers', 'wrong_object'):
        "raw builtins.TypeError: 'Opaque' object is not iterable",
    ('mujoco.object_trajectory', 'T', 'complex'):
        'accepted silently',
    ('mujoco.object_trajectory', 'T', 'inf'):
        'accepted silently',
    ('mujoco.object_trajectory', 'T', 'nan'):
        'accepted silently',
    ('mujoco.object_trajectory', 'T', 'negative'):
        'accepted silently',
    ('mujoco.object_trajectory', 'T', 'text'):
        'accepted silently',
    ('mujoco.object_trajectory', 'T', 'zero'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('mujoco.object_trajectory', 'g0', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in matmul',
    ('mujoco.object_trajectory', 'g0', 'last_row'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'nan'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'reflection'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'scaled'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'sheared'):
        'accepted silently',
    ('mujoco.object_trajectory', 'g0', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.finger_points', 'fingers', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'slices'",
    ('report.finger_points', 'fingers', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'slices'",
    ('report.finger_points', 'theta', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.finger_points', 'theta', 'object'):
        'accepted silently',
    ('report.finger_points', 'theta', 'shape'):
        'accepted silently',
    ('report.finger_points', 'theta', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.force_vectors', 'f', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.force_vectors', 'f', 'inf'):
        'accepted silently',
    ('report.force_vectors', 'f', 'nan'):
        'returned NaN',
    ('report.force_vectors', 'f', 'object'):
        'accepted silently',
    ('report.force_vectors', 'f', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.force_vectors', 'g_pc', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.force_vectors', 'g_pc', 'inf'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'last_row'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'nan'):
        'returned NaN',
    ('report.force_vectors', 'g_pc', 'reflection'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'scaled'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'shape'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'sheared'):
        'accepted silently',
    ('report.force_vectors', 'g_pc', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.grasp_frame', 'g_po', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.grasp_frame', 'g_po', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in matmul',
    ('report.grasp_frame', 'g_po', 'last_row'):
        'accepted silently',
    ('report.grasp_frame', 'g_po', 'nan'):
        'accepted silently',
    ('report.grasp_frame', 'g_po', 'reflection'):
        'accepted silently',
    ('report.grasp_frame', 'g_po', 'scaled'):
        'accepted silently',
    ('report.grasp_frame', 'g_po', 'shape'):
        'raw builtins.ValueError: matmul: Input operand 1 has a mismatch in its core dimension 0, with gufunc',
    ('report.grasp_frame', 'g_po', 'sheared'):
        'accepted silently',
    ('report.grasp_frame', 'g_po', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.grasp_frame', 'hand', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'fingers'",
    ('report.grasp_frame', 'hand', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'fingers'",
    ('report.grasp_frame', 'theta', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.grasp_frame', 'theta', 'object'):
        'accepted silently',
    ('report.grasp_frame', 'theta', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.hand_energy', 'Vb_po', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.hand_energy', 'Vb_po', 'object'):
        'accepted silently',
    ('report.hand_energy', 'Vb_po', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.hand_energy', 'dtheta', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.hand_energy', 'dtheta', 'object'):
        'accepted silently',
    ('report.hand_energy', 'dtheta', 'shape'):
        'accepted silently',
    ('report.hand_energy', 'dtheta', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.hand_energy', 'g_po', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.hand_energy', 'g_po', 'inf'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'last_row'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'nan'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'reflection'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'scaled'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'shape'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'sheared'):
        'accepted silently',
    ('report.hand_energy', 'g_po', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.hand_energy', 'hand', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'body'",
    ('report.hand_energy', 'hand', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'body'",
    ('report.hand_energy', 'theta', 'complex'):
        'raw numpy.exceptions.ComplexWarning: Casting complex values to real discards the imaginary part',
    ('report.hand_energy', 'theta', 'object'):
        'accepted silently',
    ('report.hand_energy', 'theta', 'shape'):
        'accepted silently',
    ('report.hand_energy', 'theta', 'text'):
        "raw builtins.ValueError: could not convert string to float: np.str_('a')",
    ('report.read_run', 'run_dir', 'not_path'):
        'raw builtins.TypeError: expected str, bytes or os.PathLike object, not int',
    ('report.report_html', 'run', 'not_path'):
        'raw builtins.TypeError: expected str, bytes or os.PathLike object, not int',
    ('report.write_report', 'run_dir', 'not_path'):
        'raw builtins.TypeError: expected str, bytes or os.PathLike object, not int',
    ('scene.analyze', 'scene', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'name'",
    ('scene.analyze', 'scene', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'name'",
    ('scene.derive', 'fmt', 'bogus'):
        "SceneError does not name 'fmt': /work/wt/badinput/src/handdyn/scene/scenes/pendulum.toml: expected f",
    ('scene.derive', 'fmt', 'not_text'):
        "SceneError does not name 'fmt': /work/wt/badinput/src/handdyn/scene/scenes/pendulum.toml: expected f",
    ('scene.derive', 'scene', 'not_text'):
        "raw builtins.AttributeError: 'int' object has no attribute 'kind'",
    ('scene.load_scene', 'path', 'missing'):
        "SceneError does not name 'path': /nonexistent/handdyn-missing.file: expected a scene file or a built",
    ('scene.load_scene', 'path', 'not_path'):
        'raw builtins.TypeError: expected str, bytes or os.PathLike object, not int',
    ('scene.scene_path', 'name_or_path', 'bogus'):
        "SceneError does not name 'name_or_path': bogus: expected a scene file or a built-in scene name (alle",
    ('scene.scene_path', 'name_or_path', 'not_text'):
        'raw builtins.TypeError: expected str, bytes or os.PathLike object, not int',
    ('scene.simulate_scene', 'duration', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('scene.simulate_scene', 'duration', 'text'):
        'accepted silently',
    ('scene.simulate_scene', 'scene', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'spec'",
    ('scene.simulate_scene', 'scene', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'spec'",
    ('systems.FourBar', 'k', 'zero'):
        'accepted silently',
    ('systems.FourBar', 'n', 'zero'):
        'accepted silently',
    ('systems.KnifeEdge', 'k', 'zero'):
        'accepted silently',
    ('systems.KnifeEdge', 'n', 'zero'):
        'accepted silently',
    ('systems.PlanarPendulum', 'k', 'zero'):
        'accepted silently',
    ('systems.PlanarPendulum', 'n', 'zero'):
        'accepted silently',
    ('systems.RollingDisk', 'k', 'zero'):
        'accepted silently',
    ('systems.RollingDisk', 'n', 'zero'):
        'accepted silently',
    ('systems.elastic_tendon_finger', 'r11', 'complex'):
        "raw builtins.TypeError: '<=' not supported between instances of 'complex' and 'int'",
    ('systems.elastic_tendon_finger', 'r11', 'text'):
        "raw builtins.TypeError: ufunc 'isfinite' not supported for the input types, and the inputs could not",
    ('systems.off_axis_extension', 'a', 'complex'):
        'accepted silently',
    ('systems.off_axis_extension', 'a', 'inf'):
        'accepted silently',
    ('systems.off_axis_extension', 'a', 'nan'):
        'returned NaN',
    ('systems.off_axis_extension', 'a', 'negative'):
        'accepted silently',
    ('systems.off_axis_extension', 'a', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for ** or pow(): 'str' and 'int'",
    ('systems.off_axis_extension', 'a', 'zero'):
        'accepted silently',
    ('systems.off_axis_extension', 'b', 'complex'):
        'accepted silently',
    ('systems.off_axis_extension', 'b', 'inf'):
        'returned NaN',
    ('systems.off_axis_extension', 'b', 'nan'):
        'returned NaN',
    ('systems.off_axis_extension', 'b', 'negative'):
        'accepted silently',
    ('systems.off_axis_extension', 'b', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for ** or pow(): 'str' and 'int'",
    ('systems.off_axis_extension', 'b', 'zero'):
        'raw builtins.ZeroDivisionError: float division by zero',
    ('systems.off_axis_extension', 'theta', 'complex'):
        'accepted silently',
    ('systems.off_axis_extension', 'theta', 'inf'):
        'accepted silently',
    ('systems.off_axis_extension', 'theta', 'nan'):
        'returned NaN',
    ('systems.off_axis_extension', 'theta', 'object'):
        'accepted silently',
    ('systems.off_axis_extension', 'theta', 'text'):
        "raw builtins.TypeError: ufunc 'divide' not supported for the input types, and the inputs could not b",
    ('systems.planar_ball_scene', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.planar_ball_scene', 'mass', 'text'):
        "raw builtins.TypeError: can't multiply sequence by non-int of type 'float'",
    ('systems.planar_box_scene', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.planar_box_scene', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.planar_tendon_finger', 'R1', 'complex'):
        "raw builtins.TypeError: '<=' not supported between instances of 'complex' and 'int'",
    ('systems.planar_tendon_finger', 'R1', 'text'):
        "raw builtins.TypeError: ufunc 'isfinite' not supported for the input types, and the inputs could not",
    ('systems.planar_two_finger_grasp', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.planar_two_finger_grasp', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.planar_two_finger_grasp', 'width', 'complex'):
        "raw builtins.TypeError: float() argument must be a string or a real number, not 'complex'",
    ('systems.planar_two_finger_grasp', 'width', 'inf'):
        "InputError does not name 'width': g_oc: expected finite values, got NaN or inf",
    ('systems.planar_two_finger_grasp', 'width', 'nan'):
        "InputError does not name 'width': g_oc: expected finite values, got NaN or inf",
    ('systems.planar_two_finger_grasp', 'width', 'negative'):
        "InputError does not name 'width': the point (0.59, 0.07) is out of reach of links 0.06, 0.05",
    ('systems.planar_two_finger_grasp', 'width', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'int'",
    ('systems.planar_two_finger_grasp', 'width', 'zero'):
        'accepted silently',
    ('systems.planar_writer', 'table', 'complex'):
        "InputError does not name 'table': point: expected a numeric array of shape (..., 3) (real numbers), ",
    ('systems.planar_writer', 'table', 'inf'):
        "InputError does not name 'table': point: expected finite values, got NaN or inf",
    ('systems.planar_writer', 'table', 'nan'):
        "InputError does not name 'table': point: expected finite values, got NaN or inf",
    ('systems.planar_writer', 'table', 'text'):
        "InputError does not name 'table': point: expected a numeric array of shape (..., 3) (real numbers), ",
    ('systems.random_grasp_frames', 'k', 'fractional'):
        "raw builtins.TypeError: 'float' object cannot be interpreted as an integer",
    ('systems.random_grasp_frames', 'k', 'negative'):
        'raw builtins.ValueError: negative dimensions are not allowed',
    ('systems.random_grasp_frames', 'k', 'text'):
        "raw builtins.TypeError: 'str' object cannot be interpreted as an integer",
    ('systems.random_grasp_frames', 'k', 'zero'):
        'accepted silently',
    ('systems.random_grasp_frames', 'n', 'fractional'):
        "raw builtins.TypeError: 'float' object cannot be interpreted as an integer",
    ('systems.random_grasp_frames', 'n', 'negative'):
        'raw builtins.ValueError: negative dimensions are not allowed',
    ('systems.random_grasp_frames', 'n', 'text'):
        "raw builtins.TypeError: 'str' object cannot be interpreted as an integer",
    ('systems.random_grasp_frames', 'n', 'zero'):
        'accepted silently',
    ('systems.random_grasp_frames', 'rng', 'none'):
        "raw builtins.AttributeError: 'NoneType' object has no attribute 'normal'",
    ('systems.random_grasp_frames', 'rng', 'wrong_object'):
        "raw builtins.AttributeError: 'Opaque' object has no attribute 'normal'",
    ('systems.rs_example', 'masses', 'inf'):
        'accepted silently',
    ('systems.rs_example', 'masses', 'nan'):
        'accepted silently',
    ('systems.scara_finger', 'height', 'complex'):
        "InputError does not name 'height': p: expected a numeric array of shape (..., 3) (real numbers), got",
    ('systems.scara_finger', 'height', 'inf'):
        "InputError does not name 'height': p: expected finite values, got NaN or inf",
    ('systems.scara_finger', 'height', 'nan'):
        "InputError does not name 'height': p: expected finite values, got NaN or inf",
    ('systems.scara_finger', 'height', 'negative'):
        'accepted silently',
    ('systems.scara_finger', 'height', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for -: 'str' and 'float'",
    ('systems.scara_finger', 'height', 'zero'):
        'accepted silently',
    ('systems.scara_two_finger_grasp', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.scara_two_finger_grasp', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.three_soft_finger_grasp', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.three_soft_finger_grasp', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.trifinger_ball_scene', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.trifinger_ball_scene', 'mass', 'text'):
        "raw builtins.TypeError: can't multiply sequence by non-int of type 'float'",
    ('systems.trifinger_box_scene', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.trifinger_box_scene', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.trifinger_grasp', 'mass', 'complex'):
        "InputError does not name 'mass': inertia: expected a numeric array of shape (...) (real numbers), go",
    ('systems.trifinger_grasp', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.trifinger_grasp', 'mass', 'text'):
        "raw builtins.TypeError: can't multiply sequence by non-int of type 'float'",
    ('systems.trifinger_grasp', 'radius', 'complex'):
        "InputError does not name 'radius': inertia: expected a numeric array of shape (...) (real numbers), ",
    ('systems.trifinger_grasp', 'radius', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.trifinger_grasp', 'radius', 'nan'):
        "InputError does not name 'radius': inertia: expected finite values, got NaN or inf",
    ('systems.trifinger_grasp', 'radius', 'negative'):
        'accepted silently',
    ('systems.trifinger_grasp', 'radius', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for ** or pow(): 'str' and 'int'",
    ('systems.trifinger_grasp', 'radius', 'zero'):
        "InputError does not name 'radius': inertia: expected a positive definite matrix, eigenvalues [0. 0. ",
    ('systems.two_arm_lift', 'mass', 'complex'):
        "InputError does not name 'mass': inertia: expected a numeric array of shape (...) (real numbers), go",
    ('systems.two_arm_lift', 'mass', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('systems.two_arm_lift', 'mass', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'float'",
    ('systems.two_arm_lift', 'separation', 'complex'):
        "InputError does not name 'separation': p: expected a numeric array of shape (..., 3) (real numbers),",
    ('systems.two_arm_lift', 'separation', 'inf'):
        "InputError does not name 'separation': p: expected finite values, got NaN or inf",
    ('systems.two_arm_lift', 'separation', 'nan'):
        "InputError does not name 'separation': p: expected finite values, got NaN or inf",
    ('systems.two_arm_lift', 'separation', 'negative'):
        'accepted silently',
    ('systems.two_arm_lift', 'separation', 'text'):
        "raw builtins.TypeError: unsupported operand type(s) for /: 'str' and 'int'",
    ('systems.two_arm_lift', 'separation', 'zero'):
        'accepted silently',
    ('tendons.TendonFinger', 'network', 'none'):
        "InputError does not name 'network': net: expected a handdyn.TendonNetwork, got NoneType",
    ('tendons.TendonFinger', 'network', 'wrong_object'):
        "InputError does not name 'network': net: expected a handdyn.TendonNetwork, got Opaque",
    ('tendons.TendonNetwork.from_pulleys', 'radii', 'shape'):
        'accepted silently',
    ('tendons.n_plus_one_network', 'radii', 'shape'):
        'accepted silently',
    ('tendons.tendon_tensions', 'tau', 'inf'):
        'raw builtins.RuntimeWarning: invalid value encountered in multiply',
    ('tendons.two_n_network', 'flexor_radii', 'shape'):
        'accepted silently',
}
