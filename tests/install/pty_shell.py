"""An interactive shell on a pseudo-terminal, for the completion tests (test_completion.py,
test_shell_completion.py): keys are written to it and what the terminal shows is read back."""
import os
import pty
import select
import time


class PtyShell:
    def __init__(self, path, argv, cwd, env):
        self.pid, self.fd = pty.fork()
        if self.pid == 0:
            os.chdir(cwd)
            os.execve(path, argv, env)

    def read_for(self, seconds):
        """Everything the terminal shows within `seconds` (less if the shell closes it)."""
        out = b""
        end = time.time() + seconds
        while time.time() < end:
            r, _, _ = select.select([self.fd], [], [], 0.1)
            if r:
                try:
                    chunk = os.read(self.fd, 65536)
                except OSError:
                    break
                if not chunk:
                    break
                out += chunk
        return out.decode(errors="replace")

    def send(self, text, wait):
        """Types `text` and returns what the terminal shows in the next `wait` seconds."""
        os.write(self.fd, text.encode())
        return self.read_for(wait)

    def wait(self):
        os.waitpid(self.pid, 0)
