"""Parameter files and -p rules are checked whole; each problem names the file and line or rule."""
from needle_common.param_files import (
    check_arguments, file_problems, fully_qualified_name, merge, ros_arguments, section_matches)
from needle_common.param_spec import ConfigError
import pytest

NODE = 'robot_driver'
FQN = '/robot_driver'
NAMES = ['command_timeout', 'bus.interface', 'bus.heartbeat_multiplier', 'insertion.node_id',
         'insertion.pitch']


def problems(tmp_path, text, **kw):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return path, file_problems(path, FQN, NAMES, **kw)


def section(body, node=NODE):
    return f'{node}:\n  ros__parameters:\n' + ''.join(f'    {line}\n' for line in body)


def test_valid_nested_file_passes(tmp_path):
    _, found = problems(tmp_path, section(['command_timeout: 0.1', 'bus:',
                                           '  heartbeat_multiplier: 20.0', '  interface: remote']))
    assert found == []


def test_syntax_error_names_file_line_and_column(tmp_path):
    path, found = problems(tmp_path, section(['command_timeout: 0.1', '  bus: {}']))
    assert found == [f'{path}:4:10: not valid YAML: mapping values are not allowed here']


def test_misspelled_nested_key_is_named_dotted_with_the_nearest_name(tmp_path):
    path, found = problems(tmp_path, section(['bus:', '  heartbeat_multiplyer: 20.0']))
    assert found == [f"{path}:4: unknown parameter 'bus.heartbeat_multiplyer' of {FQN}; "
                     "did you mean 'bus.heartbeat_multiplier'?"]


def test_flat_dotted_key_is_checked_as_the_nested_one(tmp_path):
    _, found = problems(tmp_path, section(['bus.heartbeat_multiplier: 20.0']))
    assert found == []


def test_syntax_error_names_the_line_where_the_unclosed_part_started(tmp_path):
    path, found = problems(tmp_path, section(['command_timeout: [0.1']))
    assert found == [f"{path}:4:1: not valid YAML: expected ',' or ']', but got '<stream end>' "
                     '(while parsing a flow sequence at line 3)']


def test_key_without_a_near_name_gets_no_suggestion(tmp_path):
    path, found = problems(tmp_path, section(['zzz: 1']))
    assert found == [f"{path}:3: unknown parameter 'zzz' of {FQN}"]


def test_group_given_one_value_is_named_with_its_members(tmp_path):
    path, found = problems(tmp_path, section(['insertion: 2']))
    assert found == [f"{path}:3: 'insertion' is a group of parameters of {FQN} "
                     '(insertion.node_id, insertion.pitch), not one parameter']


def test_every_problem_of_a_file_is_listed_by_line(tmp_path):
    _, found = problems(tmp_path, section(['comand_timeout: 0.1', 'bus:', '  interfac: x']))
    assert [p.split(': ', 1)[0].rsplit(':', 1)[1] for p in found] == ['3', '5']


def test_key_given_twice_is_named_with_both_lines(tmp_path):
    path, found = problems(tmp_path, section(['command_timeout: 0.1', 'command_timeout: 0.2']))
    assert found == [f"{path}:4: 'command_timeout' given twice (first at line 3)"]


def test_parameters_ros_declares_itself_are_accepted(tmp_path):
    _, found = problems(tmp_path, section(['use_sim_time: true']))
    assert found == []


def test_wrong_node_name_names_the_sections_found_and_the_expected_one(tmp_path):
    path, found = problems(tmp_path, section(['command_timeout: 0.1'], node='robot_drivr'))
    assert found == [f"{path}: no section for node {FQN}: sections found: 'robot_drivr' (line 1); "
                     f"did you mean '{NODE}' for 'robot_drivr'? "
                     f"(a section for it is named '{NODE}', '{FQN}' or '/**')"]


def test_sections_of_other_nodes_are_ignored_beside_this_nodes(tmp_path):
    other = section(['lambda1: 0.005'], node='needle_controller')
    text = section(['command_timeout: 0.1']) + other
    _, found = problems(tmp_path, text)
    assert found == []


@pytest.mark.parametrize('name', ['robot_driver', '/robot_driver', '/**', '/*', '/**/robot_driver',
                                  '"/**"'])
def test_sections_that_reach_the_node_are_checked(tmp_path, name):
    _, found = problems(tmp_path, section(['comand_timeout: 0.1'], node=name))
    assert len(found) == 1 and "unknown parameter 'comand_timeout'" in found[0]


@pytest.mark.parametrize('name, fqn, matches', [
    ('/**', '/ns/robot_driver', True),
    ('/*/robot_driver', '/robot_driver', False),
    ('/*/robot_driver', '/ns/robot_driver', True),
    ('/ns/**', '/robot_driver', False),
    ('ns/robot_driver', '/ns/robot_driver', True),
    ('robot_driver', '/ns/robot_driver', False),
])
def test_section_names_match_as_rclpy_matches_them(name, fqn, matches):
    assert section_matches(name, fqn) is matches


def test_nested_namespace_sections_join_with_slashes(tmp_path):
    text = 'ns:\n  robot_driver:\n    ros__parameters:\n      comand_timeout: 0.1\n'
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    found = file_problems(path, '/ns/robot_driver', NAMES)
    assert len(found) == 1 and found[0].startswith(f"{path}:4: unknown parameter 'comand_timeout'")


@pytest.mark.parametrize('text', ['', '# only a comment\n', '~\n'])
def test_empty_file_is_refused(tmp_path, text):
    path, found = problems(tmp_path, text)
    assert found == [f'{path}: empty parameter file: no parameters for {FQN} '
                     '(set NEEDLE_ALLOW_EMPTY_PARAMS=1 to start on the defaults)']


def test_empty_file_passes_when_allowed(tmp_path):
    _, found = problems(tmp_path, '', allow_empty=True)
    assert found == []


def test_section_with_no_parameters_is_not_an_empty_file(tmp_path):
    _, found = problems(tmp_path, f'{NODE}:\n  ros__parameters: {{}}\n')
    assert found == []


def test_parameters_outside_ros__parameters_are_named(tmp_path):
    path, found = problems(tmp_path, f'{NODE}:\n  command_timeout: 0.1\n')
    assert found == [f"{path}:2: 'command_timeout' under '{NODE}' is not under 'ros__parameters' "
                     '(expected NODE_NAME: ros__parameters: NAME: VALUE)']


def test_node_without_ros__parameters_is_named(tmp_path):
    path, found = problems(tmp_path, f'{NODE}:\n')
    assert len(found) == 1
    assert found[0].startswith(f"{path}:1: node '{NODE}' has no 'ros__parameters' mapping")


def test_ros__parameters_that_is_not_a_mapping_is_named(tmp_path):
    path, found = problems(tmp_path, f'{NODE}:\n  ros__parameters: 3\n')
    assert found == [f"{path}:2: 'ros__parameters' of '{NODE}' must map parameter names to values"]


def test_top_level_that_is_not_a_mapping_is_named(tmp_path):
    path, found = problems(tmp_path, '- 1\n- 2\n')
    assert found == [f'{path}:1: expected node sections (NODE_NAME: ros__parameters: ...) '
                     'at the top']


def test_missing_file_is_named(tmp_path):
    path = tmp_path / 'nowhere.yaml'
    assert file_problems(path, FQN, NAMES) == [
        f'{path}: cannot read the parameter file: No such file or directory']


def test_ros_arguments_are_read_only_inside_ros_args():
    argv = ['exe', '--params-file', 'not_ros.yaml', '--ros-args', '--params-file', 'a.yaml',
            '-p', 'x:=1', '--log-level', 'debug', '-r', '__node:=n', '--', '-p', 'y:=2',
            '--ros-args', '--param', 'z:=3', '--params-file', 'b.yaml']
    assert ros_arguments(argv) == (['a.yaml', 'b.yaml'], ['x:=1', 'z:=3'], ['__node:=n'])


@pytest.mark.parametrize('remaps, fqn', [
    ([], '/robot_driver'),
    (['__node:=driver'], '/driver'),
    (['robot_driver:__node:=driver', '__ns:=/rig'], '/rig/driver'),
    (['other:__node:=driver', 'chatter:=talk'], '/robot_driver'),
])
def test_remaps_set_the_name_sections_must_match(remaps, fqn):
    assert fully_qualified_name(NODE, remaps) == fqn


def test_check_arguments_reports_every_file_and_rule(tmp_path):
    good, bad = tmp_path / 'good.yaml', tmp_path / 'bad.yaml'
    good.write_text(section(['command_timeout: 0.1']))
    bad.write_text(section(['comand_timeout: 0.1']))
    argv = ['exe', '--ros-args', '--params-file', str(good), '--params-file', str(bad),
            '-p', 'bus.interfase:=x', '-p', 'other_node:zzz:=1', '-p', 'use_sim_time:=true']
    with pytest.raises(ConfigError) as err:
        check_arguments(argv, NODE, NAMES)
    assert str(err.value).splitlines() == [
        f"{bad}:3: unknown parameter 'comand_timeout' of {FQN}; did you mean 'command_timeout'?",
        f"--ros-args -p bus.interfase:=x: unknown parameter 'bus.interfase' of {FQN}; "
        "did you mean 'bus.interface'?"]


def test_check_arguments_passes_good_arguments(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text(section(['command_timeout: 0.1']))
    check_arguments(['exe', '--ros-args', '--params-file', str(good), '-p', 'bus.interface:=x'],
                    NODE, NAMES)


def test_a_remapped_node_needs_a_section_for_its_new_name(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text(section(['command_timeout: 0.1']))
    with pytest.raises(ConfigError, match='no section for node /driver: sections found: '
                                          "'robot_driver'"):
        check_arguments(['exe', '--ros-args', '-r', '__node:=driver', '--params-file', str(path)],
                        NODE, NAMES)


def test_merge_overrides_leaf_by_leaf_and_leaves_its_inputs_alone():
    base = {'bus': {'channel': 'can0', 'sync_period': 0.01}, 'drives': [1, 2], 'name': 'a'}
    extra = {'bus': {'channel': 'vcan0'}, 'drives': [3], 'name': {'first': 'b'}}
    merged = merge(base, extra)
    assert merged == {'bus': {'channel': 'vcan0', 'sync_period': 0.01}, 'drives': [3],
                      'name': {'first': 'b'}}
    merged['bus']['sync_period'] = 1.0
    merged['name']['first'] = 'c'
    assert base['bus']['sync_period'] == 0.01 and extra['name'] == {'first': 'b'}
